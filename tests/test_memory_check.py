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


def _plan_cube_bytes(lmax, kmax, eps, npoints, nthreads, item):
    """ducc0's own cube size (ConvolverPlan, nothing allocated): Npsi x Ntheta x Nphi values of ``item`` bytes."""
    import ducc0

    cls = ducc0.totalconvolve.ConvolverPlan if item == 8 else ducc0.totalconvolve.ConvolverPlan_f
    p = cls(lmax=lmax, kmax=kmax, npoints=npoints, epsilon=eps, nthreads=nthreads)
    return p.Npsi() * p.Ntheta() * p.Nphi() * item


@pytest.mark.parametrize("source, ncomp", [("galaxy30", 1), ("cmb_pol", 3)])
def test_interpolators_and_alm_are_every_regions_by_hand(source, ncomp):
    # The engine keeps every region's interpolator alive: the cubes add up (ducc0's plan at the run's
    # npoints = samples x detectors), and each region holds its sky a_lm ((L+1)(L+2)/2) and b_lk
    # ((K+1)(2L+2-K)/2), complex128 (16 B) plus a complex copy in the cube's precision (16 B for
    # float64): 32 B per coefficient, times T, E, B for a polarized region of a polarized sky (the
    # reference regions are polarized).  Exact integers.
    cfg = _cfg("scan.n_spin=40", "scan.n_samples=50", "output.figures=false", f'sky.source="{source}"',
               "sky.nside=32")
    est = run_memory(cfg)
    eng = est.parts["interpolation"]
    npoints = 40 * 50 * len(cfg.scan.detectors())
    cubes = alms = 0
    for e in cfg.region_engines():
        cubes += _plan_cube_bytes(e.lmax, e.kmax, cfg.engine.epsilon, npoints, cfg.engine.nthreads, 8)
        n = (e.lmax + 1) * (e.lmax + 2) // 2 + (e.kmax + 1) * (2 * e.lmax + 2 - e.kmax) // 2
        alms += ncomp * n * 32
    assert len(cfg.region_engines()) == 3 and cfg.engine.precision == "float64"
    assert eng["interpolators"] == cubes
    assert eng["a_lm"] == alms
    assert eng["sky"] == 8 * ncomp * 12 * 32 ** 2  # the sky map(s), float64 per pixel and field


def test_interpolation_scratch_is_one_engine_call():
    # ducc0's index arrays of one interpol call, 8 B per sample, and the engine calls at most its
    # default chunk (4e6 samples) at a time: 1e12 samples need 32 MB of scratch, not 8 TB
    est = run_memory(_cfg(*HUGE))
    assert est.parts["interpolation"]["interpolation scratch"] == 8 * 4_000_000
    small = run_memory(_cfg("scan.n_spin=6", "scan.n_samples=12"))
    assert small.parts["interpolation"]["interpolation scratch"] == 8 * 6 * 12
    # one float32 region is enough for the float32 scratch (24 B per sample: the pointing cast, its output and
    # the index arrays), whatever the other regions' precision
    from gsc_harmonic.convolve.harmonic import HarmonicSettings

    cfg = _cfg("scan.n_spin=6", "scan.n_samples=12")
    mixed = [HarmonicSettings(lmax=e.lmax, kmax=e.kmax, epsilon=1e-5, precision="float32" if i == 0 else "float64")
             for i, e in enumerate(cfg.region_engines())]
    assert run_memory(cfg, mixed).parts["interpolation"]["interpolation scratch"] == 24 * 6 * 12


def test_memory_check_admits_a_run_exactly_at_the_limit():
    # the check refuses a peak above the budget, not one equal to it (limit_bytes is used as it is)
    cfg = _cfg("scan.n_spin=6", "scan.n_samples=12")
    need = run_memory(cfg).total
    assert check_run_memory(cfg, limit_bytes=need).total == need
    with pytest.raises(RunMemoryError):
        check_run_memory(cfg, limit_bytes=need - 1)


def test_without_interpolators_drops_the_cubes_and_alm():
    # what no (lmax, kmax) can reduce: every stage less its interpolators and a_lm, by hand from the parts
    est = run_memory(_cfg("scan.n_spin=40", "scan.n_samples=50", "output.figures=false"))
    rest = {k: sum(v for c, v in p.items() if c not in ("interpolators", "a_lm")) for k, p in est.parts.items()}
    eng = est.parts["interpolation"]
    assert eng["interpolators"] > 0 and eng["a_lm"] > 0
    assert est.without_interpolators() == (max(rest.values()), sum(eng.values()) - eng["interpolators"] - eng["a_lm"])


def test_mission_chunk_holds_two_chunks_when_there_are_several():
    # a time line (no ring sets) in chunks of one pointing period: two chunks are alive (the one being
    # written and the next), each with its pointing buffer (theta, phi, psi, pixel: 32 B) and one float64
    # stream per region (3 x 8 B) for every sample of every detector
    cfg = _cfg('scan.preset="planck"', "mission.ring_set_reuse=false", "mission.chunk_periods=1")
    scan = scan_from_config(cfg.scan)
    m = len(scan.detectors) * round(cfg.scan.pointing_period_s * cfg.scan.sample_rate_hz)
    est = run_memory(cfg)
    chunk = est.parts["mission chunk"]
    assert chunk["pointing buffers"] == 2 * 32 * m
    assert chunk["chunk streams"] == 2 * 3 * 8 * m
    # the running state at output.nside, three copies (old, increment, new): per pixel a float64 sum for each
    # region and detector, a hit count per detector, and (the four radiometers have different polarization
    # angles: I, Q, U maps) the 6 normal-equation terms and 3 sums per region
    assert len(scan.detectors) == 4 and len({d.psi_pol for d in scan.detectors}) > 1
    assert chunk["running maps"] == 3 * 8 * 12 * cfg.output.nside ** 2 * (4 * 3 + 4 + 6 + 3 * 3)


def test_galaxy_sky_scratch_whole_up_to_nside_256_blocked_above():
    # galaxy30 up to nside 256: 720 B per sky pixel (measured 701-761 at nside 64 and 256); above, the model
    # grid (4 x the sky's pixels) in blocks of 4 Mi pixels: 72 B per sky pixel + 250 B per block pixel
    for nside, want in ((256, 720 * 12 * 256 ** 2), (512, 72 * 12 * 512 ** 2 + 250 * 4 * 2 ** 20)):
        est = run_memory(_cfg("scan.n_spin=6", "scan.n_samples=12", f"sky.nside={nside}"))
        assert est.parts["sky"]["sky scratch"] == want, nside


@pytest.mark.parametrize("pattern, per_node", [("reference", 112), ("gaussian", 64)])
def test_blk_quadrature_is_each_regions_node_count(pattern, per_node):
    # the engine's b_lk quadrature of a region: rings of step <= min(0.25 deg, pi / (2 (lmax + 1))) (order 8,
    # split at the pattern's grid breaks) times max(720, 2 kmax + 2) azimuths, 112 B per node of a gridded
    # pattern (the reference files) with an intensity sky, 64 B per node of an analytic one (gaussian);
    # each region alone (the stage holds the largest region's)
    from gsc_harmonic.convolve.harmonic import HarmonicSettings

    cfg = _cfg("scan.n_spin=6", "scan.n_samples=12", f'beam.pattern="{pattern}"')
    for r, e in zip(memory.run_regions(cfg), cfg.region_engines()):
        step = min(np.radians(0.25), np.pi / (2.0 * (e.lmax + 1)))
        q = ring_quadrature(r.theta_lo, r.theta_hi, breaks=r.breaks, max_step=step, order=8)
        want = q.theta.size * max(720, 2 * e.kmax + 2) * per_node
        st = [HarmonicSettings(lmax=e.lmax, kmax=e.kmax, epsilon=1e-5)]
        assert run_memory(cfg, st, regions=[r]).parts["pattern quadrature"]["pattern quadrature"] == want, r.name
    assert max(e.lmax for e in cfg.region_engines()) > 359  # pi / (2 (lmax + 1)) < 0.25 deg for some region


class _UnpolarizedPattern:
    """A gridded pattern seen as intensity only: every attribute its own but ``polarized``."""

    polarized = False

    def __init__(self, pattern):
        self._pattern = pattern

    def __getattr__(self, name):
        return getattr(self._pattern, name)


def test_blk_quadrature_counts_stokes_only_for_a_polarized_region_of_a_polarized_sky():
    # a polarized sky (galaxy30_pol): the reference (polarized, gridded) regions' b_lk quadrature holds
    # Q, U too, 144 B per node; the same grid read as intensity only, 112 B per node (its b_lk have no Q, U)
    from dataclasses import replace

    from gsc_harmonic.convolve.harmonic import HarmonicSettings

    cfg = _cfg("scan.n_spin=6", "scan.n_samples=12", 'beam.pattern="reference"', 'sky.source="galaxy30_pol"')
    for r, e in zip(memory.run_regions(cfg), cfg.region_engines()):
        assert r.polarized and r.pattern.source is not None
        step = min(np.radians(0.25), np.pi / (2.0 * (e.lmax + 1)))
        q = ring_quadrature(r.theta_lo, r.theta_hi, breaks=r.breaks, max_step=step, order=8)
        nodes = q.theta.size * max(720, 2 * e.kmax + 2)
        st = [HarmonicSettings(lmax=e.lmax, kmax=e.kmax, epsilon=1e-5)]
        flat = replace(r, pattern=_UnpolarizedPattern(r.pattern))
        assert not flat.polarized
        for region, per_node in ((r, 144), (flat, 112)):
            got = run_memory(cfg, st, regions=[region]).parts["pattern quadrature"]["pattern quadrature"]
            assert got == nodes * per_node, (r.name, per_node)


def test_one_pass_mission_holds_lanes_of_sums_not_a_time_line():
    # maps only, a held axis and phases that never repeat (32.5123 Hz): no pointing buffers or streams; the
    # binning scratch is the one-pass stage's lanes and fine circles (pipeline.mission.one_pass.one_pass_bytes)
    from gsc_harmonic.pipeline.mission.chunking import ChunkPlan
    from gsc_harmonic.pipeline.mission.one_pass import one_pass_bytes

    cfg = _cfg('scan.preset="planck"', "scan.sample_rate_hz=32.5123", "mission.write_tod=false",
               "mission.chunk_periods=4", "output.nside=64")
    scan = scan_from_config(cfg.scan)
    plan = ChunkPlan.from_scan(scan, cfg.mission, 64, polarized=True, lmax=max(e.lmax for e in cfg.region_engines()))
    assert plan.one_pass
    chunk = run_memory(cfg).parts["mission chunk"]
    assert "pointing buffers" not in chunk and "chunk streams" not in chunk  # zero parts are left out
    assert chunk["binning scratch"] == one_pass_bytes(12 * 64 ** 2, 4, 3, plan.circles.n_phase, 4, True)
