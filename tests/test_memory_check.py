"""The run's predicted peak memory (planner.memory): what it counts, a measured peak, and the run's refusal."""
import json
import subprocess
import sys

import numpy as np
import pytest
from cli_runs import child_env, run_main

from gsc_harmonic import cli
from gsc_harmonic.beams.quadrature import ring_quadrature
from gsc_harmonic.beams.regions import split_regions
from gsc_harmonic.config import apply_overrides, load_config
from gsc_harmonic.pipeline.paper_run import build_patterns
from gsc_harmonic.planner import (
    RunMemoryError,
    check_run_memory,
    memory,
    run_memory,
    run_memory_bytes,
)
from gsc_harmonic.scan.from_config import scan_from_config

TIB = 2.0 ** 40
#: the reported case: 10^6 rings of 10^6 samples
HUGE = ["scan.n_spin=1000000", "scan.n_samples=1000000"]


def _cfg(*overrides):
    return apply_overrides(load_config(None), list(overrides))


def test_paper_run_counts_every_array_by_hand():
    # 2 detectors at different psi_pol (a polarized run), 3 regions, N = 40 x 50 samples, output nside 8:
    # each array's bytes counted by hand from its shape and dtype (float64 / int64 = 8 B).
    n, d, r, npix = 40 * 50, 2, 3, 12 * 8 ** 2
    cfg = _cfg("scan.n_spin=40", "scan.n_samples=50", "output.nside=8", "output.figures=false",
               'scan.detector_names=["a","b"]', "scan.detector_psi_pol_deg=[0.0,45.0]")
    est = run_memory(cfg)
    eng = est.parts["interpolation"]
    assert eng["beam frames"] == n * 9 * 8          # (n_spin, n_samples, 3, 3) float64
    assert eng["pointing"] == n * 3 * 8             # theta, phi, psi float64
    assert eng["pixels"] == n * 8                   # int64 RING pixel
    assert eng["detector copies"] == d * n * (9 + 3) * 8  # each detector's frames and pointing
    assert eng["streams"] == r * d * n * 8          # one float64 stream per region and detector
    assert eng["interpolators"] > 0 and eng["a_lm"] > 0
    # maps: R intensity means + hits, and I, Q, U (3R) + normal equations (3R + 6) + rcond per pixel
    assert est.parts["maps"]["maps"] == 8 * npix * (r + 1 + 3 * r + 3 * r + 6 + 1)
    assert est.parts["pointing"] == {"beam frames": n * 72, "pointing": n * 24, "pointing scratch": n * 120}
    # the peak is the largest stage, and its components add up to it
    assert est.total == max(est.stages.values()) == sum(est.components.values())
    assert run_memory_bytes(cfg)["total"] == est.total


def test_reported_case_is_refused_naming_the_samples():
    # 1e12 samples: numpy's own error for the (1e12, 3) float64 spin axes said "21.8 TiB" (24 B x 1e12 /
    # 2^40 = 21.83); the beam frames are 72 B x 1e12 = 65.48 TiB.  The message names both and the keys.
    with pytest.raises(RunMemoryError) as err:
        check_run_memory(_cfg(*HUGE))
    msg = str(err.value)
    assert "scan.n_spin x scan.n_samples = 1e+12 samples" in msg
    assert "beam frames 65.5 TiB" in msg and "pointing 21.8 TiB" in msg
    assert "\n" not in msg and "fewer samples" in msg
    est = run_memory(_cfg(*HUGE))
    assert est.stage == "pointing" and est.total == 216 * 10 ** 12
    assert abs(est.components["pointing"] / TIB - 21.83) < 0.01  # the number numpy printed, within rounding


def test_check_leaves_headroom_of_the_available_memory(monkeypatch):
    # the run may use 90 % of MemAvailable (docs/mission.md): just above the estimate / 0.9 it runs, just below not
    cfg = _cfg("scan.n_spin=6", "scan.n_samples=12")
    need = run_memory(cfg).total
    monkeypatch.setattr(memory, "available_memory_bytes", lambda: int(need / 0.9 * 1.01))
    assert check_run_memory(cfg).total == need
    monkeypatch.setattr(memory, "available_memory_bytes", lambda: int(need / 0.9 * 0.99))
    with pytest.raises(RunMemoryError, match="at its peak"):
        check_run_memory(cfg)


def test_run_refuses_before_allocating(tmp_path, monkeypatch, capsys):
    # the CLI checks before it touches --out or builds anything: simulate must not be reached
    def boom(*a, **k):
        raise AssertionError("simulate was called")

    monkeypatch.setattr(cli, "simulate", boom)
    out = tmp_path / "run"
    rc = run_main(["run", "--out", str(out), *[a for s in HUGE for a in ("--set", s)]])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("gsc-harmonic: error: the run would need 196.5 TiB")
    assert "scan.n_spin x scan.n_samples = 1e+12 samples: pointing scratch 109.1 TiB, beam frames 65.5 TiB" in err
    assert not out.exists()


def test_mission_check_refuses_a_huge_chunk(monkeypatch, capsys, tmp_path):
    # planck preset: the whole mission in one chunk of a time line (no ring sets): its pointing buffer holds
    # theta, phi, psi and the pixel (32 B) and its streams one float64 per region (3 x 8 B) of every sample
    cfg = _cfg('scan.preset="planck"', "mission.ring_set_reuse=false", "mission.chunk_periods=100000")
    scan = scan_from_config(cfg.scan)
    m = len(scan.detectors) * scan.n_samples
    est = run_memory(cfg)
    assert est.stage == "mission chunk" and est.largest == "pointing buffers"
    assert est.components["pointing buffers"] == 32 * m and est.components["chunk streams"] == 3 * 8 * m
    rc = run_main(["run", "--out", str(tmp_path / "m"), "--set", 'scan.preset="planck"',
                   "--set", "mission.ring_set_reuse=false", "--set", "mission.chunk_periods=100000"])
    err = capsys.readouterr().err
    assert rc == 2 and "mission.chunk_periods = 100000 pointing periods" in err
    assert "smaller mission.chunk_periods" in err


def test_reference_stand_ins_have_the_files_quadrature():
    # the estimate counts the reference regions' quadrature nodes from the files' grids without writing
    # them; the regions split from the written files must give the same rings in both quadratures
    cfg = load_config(None)
    real = split_regions(build_patterns(cfg.beam), edges=np.radians(cfg.beam.edges_deg),
                         names=cfg.beam.region_names)
    stand = memory.run_regions(cfg)
    for a, b, e in zip(stand, real, cfg.region_engines()):
        assert (a.name, a.theta_lo, a.theta_hi, a.polarized) == (b.name, b.theta_lo, b.theta_hi, b.polarized)
        for step in (np.radians(0.25), np.pi / (2.0 * (e.lmax + 1))):
            qa = ring_quadrature(a.theta_lo, a.theta_hi, breaks=a.breaks, max_step=step)
            qb = ring_quadrature(b.theta_lo, b.theta_hi, breaks=b.breaks, max_step=step)
            assert qa.theta.size == qb.theta.size, (a.name, step)


_PROBE = r"""
import json, sys
from gsc_harmonic.config import apply_overrides, load_config
from gsc_harmonic.conventions import frames_to_euler
from gsc_harmonic.maps.binning import pixel_of_pointing
from gsc_harmonic.scan.from_config import scan_from_config
def status(key):
    with open("/proc/self/status") as fh:
        return next(int(l.split()[1]) * 1024 for l in fh if l.startswith(key))
cfg = apply_overrides(load_config(None), sys.argv[1:])
geom = scan_from_config(cfg.scan)
with open("/proc/self/clear_refs", "w") as fh:
    fh.write("5")
base = status("VmRSS")
frames = geom.beam_frames(coord="G")
pointing = frames_to_euler(frames)
pixel = pixel_of_pointing(pointing[..., 0], pointing[..., 1], cfg.output.nside)
print(json.dumps(status("VmHWM") - base))
"""


def test_pointing_stage_matches_a_measured_peak():
    # The pointing stage as the paper run makes it (beam frames, then theta/phi/psi, then pixels), in a
    # fresh process: its peak resident set above the baseline.  Measured 216.2-216.8 B per sample at
    # 1e6 and 4e6 samples (validate/measure_run_memory.py); the prediction must hold within 15 %
    # (page rounding and the allocator are < 1 %; 15 % leaves room for another numpy's temporaries).
    try:
        with open("/proc/self/clear_refs", "w") as fh:
            fh.write("5")
    except OSError:
        pytest.skip("needs Linux /proc/self/clear_refs to reset the peak resident set")
    sets = ["scan.n_spin=1000", "scan.n_samples=1000"]
    proc = subprocess.run([sys.executable, "-c", _PROBE, *sets], capture_output=True, text=True, env=child_env(),
                          timeout=120, check=False)
    assert proc.returncode == 0, proc.stderr[-2000:]
    measured = json.loads(proc.stdout.strip().splitlines()[-1])
    predicted = sum(run_memory(_cfg(*sets)).parts["pointing"].values())
    assert 0.85 <= predicted / measured <= 1.15, (predicted, measured)
