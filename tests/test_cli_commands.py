"""``gsc-harmonic plan`` and ``compare`` through the command line, and main()'s one-line errors."""
import re

import ducc0
import h5py
import numpy as np
import pytest
from cli_runs import run_main

from gsc_harmonic import cli
from gsc_harmonic.config import apply_overrides, load_config
from gsc_harmonic.planner import format_bytes, memory, report, run_memory

#: a small plan: 6 rings of 12 samples, a Gaussian beam (no GRASP files to write); the nside-16 synthetic
#: Galaxy is band-limited at 3 x 16 - 1 = 47
SMALL = ["sky.nside=16", "scan.n_spin=6", "scan.n_samples=12", "output.nside=4", 'beam.pattern="gaussian"']
HUGE = ["scan.n_spin=1000000", "scan.n_samples=1000000"]


def _sets(settings):
    return [a for s in settings for a in ("--set", s)]


def _cube_gib(cfg, npoints):
    """The configured interpolators' cubes from ducc0's own plan (Npsi x Ntheta x Nphi float64), GiB."""
    total = 0
    for r in cfg.region_engines():
        p = ducc0.totalconvolve.ConvolverPlan(lmax=r.lmax, kmax=r.kmax, npoints=npoints, epsilon=cfg.engine.epsilon,
                                              nthreads=0)
        total += p.Npsi() * p.Ntheta() * p.Nphi() * 8
    return total / 2 ** 30


def test_plan_small_config_prints_the_table_and_fits(capsys):
    cfg = apply_overrides(load_config(None), SMALL)
    rc = run_main(["plan", *_sets(SMALL)])
    out = capsys.readouterr().out
    assert rc == 0
    assert out.startswith("harmonic-engine plan: 72 samples")  # 6 x 12
    assert "lmax_ref=47," in out                                 # the sky's band limit
    chosen = re.search(r"--set engine\.lmax=\[(\d+),(\d+),(\d+)\] --set engine\.kmax=\[(\d+),(\d+),(\d+)\]", out)
    assert chosen and all(int(v) <= 47 for v in chosen.groups()[:3])
    # the configured table's cube total is ducc0's own plan at the run's npoints (72), to the printed 1e-3 GiB
    totals = re.findall(r"^\s+total\s+([0-9.]+)\s", out, flags=re.MULTILINE)
    assert abs(float(totals[1]) - _cube_gib(cfg, 72)) <= 1e-3
    # the run-memory block prints the estimate 'gsc-harmonic run' checks, for the configured settings
    assert f"configured settings: peak {format_bytes(run_memory(cfg, engine='harmonic').total)}" in out
    assert "'gsc-harmonic run' starts it" in out
    assert out.rstrip().splitlines()[-1].startswith("fits: yes")


def test_plan_oversized_config_exits_1_with_the_reason(capsys, monkeypatch):
    # 1e12 samples: no lmax / kmax can help, so no accuracy model is built (plan() must not be reached)
    def boom(*a, **k):
        raise AssertionError("the accuracy plan was built")

    monkeypatch.setattr(report, "plan", boom)
    rc = run_main(["plan", *_sets(HUGE)])
    out = capsys.readouterr().out
    assert rc == 1
    last = out.rstrip().splitlines()[-1]
    assert last.startswith("fits: NO; the run would need 196.5 TiB at its peak (pointing)")
    # 72 B and 24 B per sample x 1e12 samples / 2^40 = 65.48 and 21.83 TiB
    assert "scan.n_spin x scan.n_samples = 1e+12 samples: pointing scratch 109.1 TiB, beam frames 65.5 TiB, " \
           "pointing 21.8 TiB" in last
    assert "'gsc-harmonic run' refuses it" in out


def test_plan_and_run_refuse_alike_under_the_same_budget(tmp_path, capsys, monkeypatch):
    # plan --memory-limit-gib L and a run on a machine whose 90 % of MemAvailable is L: same estimate, same no
    limit = 0.1 * 2 ** 30
    monkeypatch.setattr(memory, "available_memory_bytes", lambda: int(limit / 0.9))
    monkeypatch.setattr(cli, "simulate", lambda *a, **k: pytest.fail("simulate was called"))
    rc_plan = run_main(["plan", "--memory-limit-gib", "0.1", *_sets(SMALL)])
    plan_out = capsys.readouterr().out
    rc_run = run_main(["run", "--out", str(tmp_path / "r"), *_sets(SMALL)])
    run_err = capsys.readouterr().err
    assert (rc_plan, rc_run) == (1, 2)
    need = re.search(r"the run would need ([0-9.]+ MiB) at its peak \((\w[\w ]*)\)", run_err)
    assert need and f"configured settings: peak {need.group(1)} ({need.group(2)})" in plan_out
    assert f"the run would need {need.group(1)} at its peak" in plan_out


def _numpy_memory_error():
    np.empty((10 ** 7, 10 ** 7, 3))  # 2.13 PiB: numpy's _ArrayMemoryError, nothing allocated


def _ducc0_error():
    z = np.zeros((1, 10), dtype=np.complex128)
    ducc0.totalconvolve.Interpolator(sky=z, beam=z, separate=False, lmax=3, kmax=5, epsilon=1e-5, nthreads=1)


def _h5py_error(path):
    path.write_text("not HDF5\n")
    h5py.File(path, "r")


@pytest.mark.parametrize("raiser, fragments", [
    ("numpy", ["out of memory: Unable to allocate 2.13 PiB for an array with shape (10000000, 10000000, 3)",
               "'gsc-harmonic plan' with the same configuration"]),
    ("ducc0", ["RuntimeError: ducc0 assertion failure: mmax must not be larger than lmax",
               "(in 'gsc-harmonic show-config', configuration CFG"]),
    ("h5py", ["OSError: Unable to synchronously open file (file signature not found)",
              "(in 'gsc-harmonic show-config', configuration CFG"]),
    ("type", ["TypeError: unsupported", "-v shows the traceback"]),
])
def test_every_escaping_error_is_one_line(raiser, fragments, tmp_path, capsys, monkeypatch):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[scan]\nn_spin = 6\n")

    def handler(args):
        if raiser == "numpy":
            _numpy_memory_error()
        elif raiser == "ducc0":
            _ducc0_error()
        elif raiser == "h5py":
            _h5py_error(tmp_path / "x.h5")
        raise TypeError("unsupported operand")

    monkeypatch.setattr(cli, "_cmd_show_config", handler)
    rc = run_main(["show-config", str(cfg)])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and err.startswith("gsc-harmonic: error: "), err
    for f in fragments:
        assert f.replace("CFG", str(cfg)) in err, err
    # with -v the exception itself comes out (with its traceback)
    with pytest.raises((MemoryError, RuntimeError, OSError, TypeError)):
        run_main(["-v", "show-config", str(cfg)])


def test_package_errors_stay_as_they_are(tmp_path, capsys):
    # a ValueError the package raises names its key itself: printed unchanged, no type, no context
    rc = run_main(["show-config", "--set", "scan.n_spin=0"])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and "scan.n_spin" in err
    assert "ValueError" not in err and "-v shows" not in err


# ``gsc-harmonic compare`` has only --out and --paper-resolution; its default (coarse) run takes ~80 s
# on a 2-core machine (GSC 12 s, beam distortion 25 s, destriping 36 s), so only its argument handling
# and refusals are tested here (tests/test_compare.py runs the comparison itself at a small size).
def test_compare_needs_out(capsys):
    with pytest.raises(SystemExit) as ex:
        run_main(["compare"])
    assert ex.value.code == 2 and "--out" in capsys.readouterr().err


@pytest.mark.parametrize("kind", ["foreign files", "a file"])
def test_compare_refuses_an_unusable_out_in_one_line(kind, tmp_path, capsys, monkeypatch):
    monkeypatch.setattr(cli, "run_comparison", lambda *a, **k: pytest.fail("run_comparison was called"))
    out = tmp_path / "out"
    if kind == "a file":
        out.write_text("x")
    else:
        out.mkdir()
        (out / "keep.txt").write_text("mine")
    rc = run_main(["compare", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and err.count("\n") == 1 and err.startswith("gsc-harmonic: error: ") and str(out) in err
    if kind == "a file":
        assert out.read_text() == "x"
    else:
        assert sorted(p.name for p in out.iterdir()) == ["keep.txt"] and (out / "keep.txt").read_text() == "mine"


# ------------------------------------------------------------------ mutation audit: options reach their keys
# In-process runs with the pipeline stubbed: what each option and [output] key hands to the run (fast).
class _Recorder:
    def __init__(self, monkeypatch):
        from types import SimpleNamespace

        self.calls = {}
        products = SimpleNamespace(signals={"main": np.zeros(3)}, engine="stub", pixel=np.zeros(3, dtype=int),
                                   fractions={"main": 1.0})

        def prepare(out, *, kind, identity, overwrite, resume):
            self.calls["prepare"] = dict(out=str(out), kind=kind, overwrite=overwrite, resume=resume)

        def simulate(cfg, *, progress, comm):
            self.calls["simulate"] = dict(cfg=cfg, progress=progress)
            return products

        def write_run(out, cfg, prods, *, figures):
            self.calls["write_run"] = dict(out=str(out), figures=figures)

        monkeypatch.setattr(cli, "prepare_run_dir", prepare)
        monkeypatch.setattr(cli, "simulate", simulate)
        monkeypatch.setattr(cli, "write_run", write_run)
        monkeypatch.setattr(cli, "run_mission", lambda *a, **k: pytest.fail("run_mission was called"))


def test_run_options_and_output_keys_reach_the_run(tmp_path, capsys, monkeypatch):
    rec = _Recorder(monkeypatch)
    out = str(tmp_path / "a")
    # defaults: the configured engine, figures on, no overwrite, progress shown
    assert run_main(["run", "--out", out, *_sets(SMALL)]) == 0
    assert rec.calls["prepare"] == dict(out=out, kind="paper", overwrite=False, resume=False)
    assert rec.calls["simulate"]["cfg"].engine.kind == "harmonic" and rec.calls["simulate"]["progress"] is True
    assert rec.calls["write_run"] == dict(out=out, figures=True)
    assert f"wrote {out}/ (stub engine, 3 samples" in capsys.readouterr().out
    # the options: --engine, --overwrite, --no-figures, -q
    assert run_main(["-q", "run", "--out", out, "--engine", "direct", "--overwrite", "--no-figures",
                     *_sets(SMALL)]) == 0
    assert rec.calls["simulate"]["cfg"].engine.kind == "direct" and rec.calls["simulate"]["progress"] is False
    assert rec.calls["prepare"]["overwrite"] is True and rec.calls["write_run"]["figures"] is False
    assert capsys.readouterr().out == ""
    # the [output] keys stand in for --out, --overwrite and --no-figures
    other = str(tmp_path / "b")
    assert run_main(["-q", "run", *_sets(SMALL), "--set", f"output.directory={other}", "--set",
                     "output.overwrite=true", "--set", "output.figures=false"]) == 0
    assert rec.calls["prepare"] == dict(out=other, kind="paper", overwrite=True, resume=False)
    assert rec.calls["write_run"] == dict(out=other, figures=False)
    # --out wins over output.directory
    assert run_main(["-q", "run", "--out", out, *_sets(SMALL), "--set", f"output.directory={other}"]) == 0
    assert rec.calls["prepare"]["out"] == out


def test_run_without_an_output_directory_is_refused(capsys, monkeypatch):
    _Recorder(monkeypatch)
    assert run_main(["run", *_sets(SMALL)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no output directory" in err and "--out" in err


def test_planck_run_with_the_direct_engine_is_refused(tmp_path, capsys, monkeypatch):
    _Recorder(monkeypatch)
    assert run_main(["run", "--out", str(tmp_path / "m"), "--engine", "direct", "--set", "scan.preset=planck"]) == 2
    err = capsys.readouterr().err
    assert "harmonic engine only" in err and err.count("\n") == 1
    assert not (tmp_path / "m").exists()


def test_plan_hands_target_and_memory_limit_in_bytes(monkeypatch):
    seen = {}

    def plan_command(cfg, *, target, memory_limit_bytes):
        seen.update(cfg=cfg, target=target, limit=memory_limit_bytes)
        return 0

    monkeypatch.setattr(cli, "plan_command", plan_command)
    assert run_main(["plan", *_sets(SMALL)]) == 0
    # the help's defaults: --target 1e-3, no limit given (the planner takes 90 % of available memory)
    assert seen["target"] == 1e-3 and seen["limit"] is None
    assert seen["cfg"] == apply_overrides(load_config(None), SMALL)
    assert run_main(["plan", "--target", "0.02", "--memory-limit-gib", "1.5"]) == 0
    assert seen["target"] == 0.02 and seen["limit"] == 1610612736  # 1.5 GiB = 1.5 x 2^30 bytes


@pytest.mark.parametrize("flags, level", [([], "WARNING"), (["-q"], "ERROR"), (["-v"], "INFO"),
                                          (["-vv"], "DEBUG")])
def test_verbosity_flags_set_the_package_log_level(flags, level, monkeypatch):
    import logging

    # --help: "-v: info, -vv: debug"; -q: "only errors"
    seen = {}

    def show_config(args):
        seen["level"] = logging.getLogger("gsc_harmonic").level
        return 0

    monkeypatch.setattr(cli, "_cmd_show_config", show_config)
    assert run_main([*flags, "show-config"]) == 0
    assert logging.getLevelName(seen["level"]) == level
