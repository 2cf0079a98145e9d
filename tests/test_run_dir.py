"""A run directory is one consistent thing: its manifest run.json, --overwrite, --resume (docs/file_formats.md).

Runs are tiny: a paper run of 6 x 12 samples without figures, a mission of two
600-sample periods with one detector (`MISSION`).  Successful runs and refusals
call ``cli.main`` in-process; the one SIGKILL test runs a child process.  The
identities compared here are exact JSON values (no tolerance: a key either
matches or the refusal names it).
"""
from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import threading
from datetime import datetime
from pathlib import Path

import ducc0
import h5py
import healpy as hp
import matplotlib.pyplot as plt
import numpy as np
import pytest
from cli_runs import child_env, run_main, set_args, temporaries, tree_digest

from gsc_harmonic import cli
from gsc_harmonic._version import __version__
from gsc_harmonic.beams.analytic import SchematicPattern
from gsc_harmonic.beams.regions import split_regions
from gsc_harmonic.config import MissionConfig, RunConfig, apply_overrides, load_config
from gsc_harmonic.convolve.harmonic import HarmonicEngine, HarmonicSettings
from gsc_harmonic.io import run_dir as run_dir_module
from gsc_harmonic.io.atomic import write_text
from gsc_harmonic.io.run_dir import (
    OutputDirInUseError,
    ResumeRefusedError,
    abandon_run_dir,
    foreign_entries,
    prepare_run_dir,
)
from gsc_harmonic.io.run_manifest import (
    FORMAT,
    MANIFEST,
    begin_run,
    describe_differences,
    file_sha256,
    finish_run,
    identity_differences,
    is_temporary,
    read_manifest,
    run_identity,
)
from gsc_harmonic.pipeline import run_outputs
from gsc_harmonic.pipeline.mission import (
    MISSION_FILE,
    PARTIAL_FILE,
    run_mission,
    stream,
    stream_mission,
)
from gsc_harmonic.pipeline.mission.run import mission_identity
from gsc_harmonic.scan.planck import PlanckScan
from gsc_harmonic.sky.base import Sky

#: a paper run of 6 rings x 12 samples, schematic pattern, lmax 16 (~2 s)
PAPER = ("scan.n_spin=6", "scan.n_samples=12", "beam.pattern=schematic", "sky.nside=16",
         "engine.lmax=[16,16,16]", "engine.kmax=[2,4,4]", "output.nside=4")
#: a mission of two 600-sample periods (1 Hz, 60 s spin), one chunk each, one detector (~2 s)
MISSION = ("scan.preset=planck", "scan.sample_rate_hz=1.0", "scan.pointing_period_s=600.0",
           f"scan.mission_days={2 * 600 / 86400!r}", "mission.chunk_periods=1", "beam.pattern=schematic",
           "sky.nside=16", "engine.lmax=[16,16,16]", "engine.kmax=[2,4,4]", "output.nside=8",
           "engine.epsilon=1e-8", "engine.nthreads=1", 'scan.detector_names=["a"]',
           "scan.detector_theta_b_deg=[4.0]", "scan.detector_phi_b_deg=[150.0]", "scan.detector_psi_pol_deg=[0.0]")


class Stop(KeyboardInterrupt):
    pass


def _stop_after_first_chunk(done, total):
    if done == 1:
        raise Stop


def _cfg(settings, *more):
    return apply_overrides(RunConfig(), [*settings, *more])


def _run(out, settings, *args):
    """``gsc-harmonic -q run --out OUT --set ...settings... *args`` (a ``--set`` in ``args`` wins)."""
    return run_main(["-q", "run", "--out", str(out), *set_args(settings), *args])


def _error_line(capsys) -> str:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err  # one line, no traceback
    return err[0]


def _contents(path):
    """Every dataset (values) and root attribute of an HDF5 file."""
    data = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda n, o: data.__setitem__(n, o[()]) if isinstance(o, h5py.Dataset) else None)
        attrs = {k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in f.attrs.items()}
    return data, attrs


# ------------------------------------------------------------------ the manifest
def test_manifest_of_a_complete_paper_run(tmp_path):
    out = tmp_path / "paper"
    assert _run(out, PAPER, "--no-figures") == 0
    m = read_manifest(out)
    assert m["format"] == FORMAT and m["status"] == "complete" and m["kind"] == "paper"
    assert m["package_version"] == __version__
    assert m["identity"] == run_identity(load_config(out / "config.toml"))
    assert datetime.fromisoformat(m["started"]) <= datetime.fromisoformat(m["finished"])
    # the files listed are exactly the others of the directory, with their sizes in bytes
    on_disk = {p.relative_to(out).as_posix(): p.stat().st_size for p in out.rglob("*") if p.is_file()}
    on_disk.pop(MANIFEST)
    assert {e["path"]: e["bytes"] for e in m["files"]} == on_disk
    assert set(on_disk) == {"config.toml", "tod.h5", "maps.fits", "summary.json"}


def test_identity_is_the_configuration_and_the_input_files(tmp_path):
    cfg = _cfg(PAPER)
    ident = run_identity(cfg)
    assert "directory" not in ident["output"] and "overwrite" not in ident["output"]
    assert "figures" not in ident["output"] and ident["output"]["nside"] == 4
    assert ident["scan"]["n_samples"] == 12 and ident["sky"]["seed"] == cfg.sky.seed and ident["inputs"] == {}
    # the output keys that do not change the contents do not change the identity
    assert run_identity(_cfg(PAPER, "output.figures=false", "output.directory=x", "output.overwrite=true")) == ident
    # every other key does, and is named with its two values
    assert identity_differences(ident, run_identity(_cfg(PAPER, "output.nside=8"))) == [("output.nside", 4, 8)]
    # a FITS sky and a GRASP file count by their bytes, not their names
    sky = tmp_path / "sky.fits"
    hp.write_map(sky, np.ones(hp.nside2npix(4)), dtype=np.float64)
    grd = tmp_path / "main.grd"
    grd.write_text("a GRASP file\n")
    with_files = _cfg(PAPER, f'sky.source="{sky}"', f'beam.main="{grd}"')
    a = run_identity(with_files)
    assert set(a["inputs"]) == {"sky.source", "beam.main"} and a["inputs"]["sky.source"].startswith("sha256:")
    hp.write_map(sky, 2.0 * np.ones(hp.nside2npix(4)), dtype=np.float64, overwrite=True)
    grd.write_text("another GRASP file\n")
    diffs = identity_differences(a, run_identity(with_files))
    assert [k for k, _, _ in diffs] == ["inputs.sky.source", "inputs.beam.main"]
    text = describe_differences(diffs, limit=1)
    assert text.startswith("inputs.sky.source: sha256:") and "-> sha256:" in text and text.endswith("and 1 more")


def test_mission_identity_holds_the_thread_count():
    # ducc0's interpolation differs in the last bits between thread counts (measured: up to 5e-16 of
    # the peak, in 87 % of the main region's samples, nthreads 1 against 2), so the count is part of it
    one, two = mission_identity(_cfg(MISSION)), mission_identity(_cfg(MISSION, "engine.nthreads=2"))
    assert one["threads"] == 1 and two["threads"] == 2
    assert identity_differences(one, two) == [("engine.nthreads", 1, 2), ("threads", 1, 2)]
    assert mission_identity(_cfg(MISSION, "engine.nthreads=0"))["threads"] == ducc0.misc.thread_pool_size()


# ------------------------------------------------------------------ fresh runs and --overwrite
def test_out_that_is_a_file_is_refused_without_suggesting_overwrite(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("mine")
    assert _run(f, PAPER) == 2
    line = _error_line(capsys)
    assert str(f) in line and "not a directory" in line and "--overwrite" not in line
    assert f.read_text() == "mine"


def test_overwrite_refuses_a_directory_with_other_files(tmp_path, capsys):
    out = tmp_path / "home"
    (out / "data").mkdir(parents=True)
    for name in ("notes.txt", "tod.h5", "b.txt", "c.txt", "d.txt"):
        (out / name).write_text("mine")
    (out / "figures").mkdir()
    (out / "figures" / "plot.pdf").write_text("mine")
    (out / "maps.fits").symlink_to(out / "notes.txt")
    before = tree_digest(out)
    assert _run(out, PAPER, "--overwrite") == 2
    line = _error_line(capsys)
    assert "not a previous run's" in line and "b.txt, c.txt, d.txt, data/ and 3 more" in line
    assert tree_digest(out) == before, "a refused --overwrite deleted something"
    assert foreign_entries(out, None) == ["b.txt", "c.txt", "d.txt", "data/", "figures/plot.pdf", "maps.fits",
                                          "notes.txt"]


def test_overwrite_with_a_failing_write_leaves_no_old_product(tmp_path, capsys, monkeypatch):
    out = tmp_path / "run"
    assert _run(out, PAPER, "--no-figures") == 0  # alpha = 80 deg
    (out / ".summary.json.tmp-999999").write_text("left by a killed process")

    def disk_full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(hp, "write_map", disk_full)  # maps.fits fails, after config.toml and tod.h5
    assert _run(out, PAPER, "--overwrite", "--set", "scan.alpha_deg=90") == 2
    line = _error_line(capsys)
    assert str(out / "maps.fits") in line and "No space left on device" in line  # the file is named
    assert {p.name for p in out.iterdir()} == {MANIFEST, "config.toml", "tod.h5"}  # nothing of the old run
    m = read_manifest(out)
    assert m["status"] == "incomplete" and m["identity"]["scan"]["alpha_deg"] == 90.0
    assert load_config(out / "config.toml").scan.alpha_deg == 90.0


def test_interrupt_during_figures_marks_the_directory_incomplete(tmp_path, capsys, monkeypatch):
    def interrupted(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(run_outputs, "plot_pattern_sphere", interrupted)  # the first figure
    out = tmp_path / "run"
    assert _run(out, PAPER) == 130
    err = capsys.readouterr().err
    assert 'marked incomplete (run.json status "incomplete")' in err and "--overwrite" in err
    assert "no partial file" not in err
    assert read_manifest(out)["status"] == "incomplete" and "files" not in read_manifest(out)
    assert not temporaries(out)


_KILLED_CHILD = textwrap.dedent("""
    import os, signal, sys
    import healpy

    def killed(filename, *args, **kwargs):
        with open(filename, "wb") as fh:
            fh.write(b"SIMPLE  =                    T / half a file")
        os.kill(os.getpid(), signal.SIGKILL)

    healpy.write_map = killed
    from gsc_harmonic.cli import main
    sys.exit(main(sys.argv[1:]))
""")


def test_sigkill_leaves_a_directory_marked_incomplete_that_overwrite_cleans(tmp_path):
    out = tmp_path / "run"
    proc = subprocess.run([sys.executable, "-c", _KILLED_CHILD, "-q", "run", "--out", str(out), "--no-figures",
                           *set_args(PAPER)], env=child_env(), capture_output=True, text=True, timeout=300,
                          check=False)
    assert proc.returncode == -signal.SIGKILL, proc.stderr
    assert read_manifest(out)["status"] == "incomplete"  # written before any product
    assert (out / "config.toml").exists() and temporaries(out)
    assert _run(out, PAPER, "--overwrite", "--no-figures") == 0
    assert not temporaries(out) and read_manifest(out)["status"] == "complete"


def test_one_sample_per_circle_writes_the_figures_it_can(tmp_path, monkeypatch):
    def blank(*args, **kwargs):  # figures that take no circle (pattern) or only a map: skip their cost
        return plt.figure(figsize=(1, 1))

    for name in ("plot_pattern_sphere", "plot_pattern_cuts", "plot_coadded_maps"):
        monkeypatch.setattr(run_outputs, name, blank)
    out = tmp_path / "run"
    assert _run(out, PAPER, "--set", "scan.n_samples=1") == 0
    figs = {p.name for p in (out / "figures").iterdir()}
    # no Fourier modes or scan view of a one-sample circle; the others as usual
    assert figs == {"pattern_sphere.png", "pattern_cuts.png", "ring_streams.png", "coadded_maps.png",
                    "gsc_spectra.png"}
    m = read_manifest(out)
    assert m["status"] == "complete" and {e["path"] for e in m["files"]} >= {f"figures/{f}" for f in figs}


def test_prepare_run_dir_states(tmp_path):
    ident = {"a": 1}
    new = prepare_run_dir(tmp_path / "x" / "y", kind="paper", identity=ident)
    assert read_manifest(new)["status"] == "incomplete"
    with pytest.raises(OutputDirInUseError, match=str(new)):
        prepare_run_dir(new, kind="paper", identity=ident)
    (new / "tod.h5").write_text("old")
    prepare_run_dir(new, kind="paper", identity={"a": 2}, overwrite=True)
    assert [p.name for p in new.iterdir()] == [MANIFEST] and read_manifest(new)["identity"] == {"a": 2}


# ------------------------------------------------------------------ --resume
def test_resume_into_a_paper_run_is_refused(tmp_path, capsys):
    out = tmp_path / "paper"
    assert _run(out, PAPER, "--no-figures") == 0
    before = tree_digest(out)
    assert _run(out, MISSION, "--resume") == 2
    line = _error_line(capsys)
    assert "not a mission run directory" in line and "paper run" in line and "--overwrite" in line
    assert tree_digest(out) == before
    # a directory of files but no run.json is refused too
    (out / MANIFEST).unlink()
    assert _run(out, MISSION, "--resume") == 2
    assert "has no run.json" in _error_line(capsys)


def test_resume_of_a_paper_configuration_is_refused(tmp_path, capsys):
    assert _run(tmp_path / "p", PAPER, "--resume") == 2
    line = _error_line(capsys)
    assert "--resume applies to scan.preset" in line and "missions only" in line
    assert not (tmp_path / "p").exists()


def test_interrupted_mission_resumed_by_the_cli_equals_an_uninterrupted_one(tmp_path, capsys):
    whole = run_mission(_cfg(MISSION), tmp_path / "whole", progress=False)
    with pytest.raises(Stop):
        run_mission(_cfg(MISSION), tmp_path / "cut", progress=False, on_chunk=_stop_after_first_chunk)
    assert read_manifest(tmp_path / "cut")["status"] == "incomplete"
    # a different output.nside is refused, named with both values (before: a broadcast error mid-run)
    assert _run(tmp_path / "cut", MISSION, "--resume", "--set", "output.nside=16") == 2
    assert "differs in output.nside: 8 -> 16" in _error_line(capsys)
    assert _run(tmp_path / "cut", MISSION, "--resume", "--set", "engine.nthreads=2") == 2
    assert "engine.nthreads: 1 -> 2" in _error_line(capsys)
    assert _run(tmp_path / "cut", MISSION, "--resume") == 0
    m = read_manifest(tmp_path / "cut")
    assert m["status"] == "complete" and m["started"] <= m["resumed"] <= m["finished"]
    assert {e["path"] for e in m["files"]} == {MISSION_FILE, "maps.fits", "config.toml", "summary.json"}
    # dataset by dataset and attribute by attribute (the HDF5 bytes differ: the layout is HDF5's)
    a, attrs_a = _contents(tmp_path / "whole" / MISSION_FILE)
    b, attrs_b = _contents(tmp_path / "cut" / MISSION_FILE)
    assert attrs_a == attrs_b and a.keys() == b.keys()
    for name in a:
        if a[name].dtype.kind != "f":  # hits, pixels, chunk counters: exactly
            np.testing.assert_array_equal(a[name], b[name], err_msg=name)
            continue
        # signals, maps, sums: to 4 ulp of each dataset's largest value.  Not bit for bit: in this
        # module's process (after its earlier runs) two builds of one interpolator were seen to
        # interpolate the same pointings 1-2 ulp apart, intermittently, with identical sky and b_lk
        # (docs/mission.md, "What is computed and written"); a fresh process resumes bit for bit
        # (tests/test_interrupts.py).  A resume that lost or doubled a chunk errs by the chunk itself.
        scale = float(np.max(np.abs(a[name]), initial=0.0))
        np.testing.assert_allclose(b[name], a[name], rtol=0, atol=4 * np.finfo(float).eps * scale, err_msg=name)
    assert whole.complete


def test_resume_with_another_sky_file_of_the_same_name_is_refused(tmp_path, capsys, rng):
    sky = tmp_path / "sky.fits"
    hp.write_map(sky, 1e-3 * (1.0 + rng.random(hp.nside2npix(16))), dtype=np.float64)
    settings = (*MISSION, f'sky.source="{sky}"')
    out = tmp_path / "m"
    assert _run(out, settings) == 0
    assert _run(out, settings, "--resume") == 0  # the same file: only the products are rewritten
    hp.write_map(sky, 1e-3 * (1.0 + rng.random(hp.nside2npix(16))), dtype=np.float64, overwrite=True)
    before = tree_digest(out)
    assert _run(out, settings, "--resume") == 2
    assert "differs in inputs.sky.source: sha256:" in _error_line(capsys)
    assert tree_digest(out) == before


def test_partial_file_checks_the_full_identity_without_a_manifest(tmp_path):
    out = tmp_path / "m"
    with pytest.raises(Stop):
        run_mission(_cfg(MISSION), out, progress=False, on_chunk=_stop_after_first_chunk)
    (out / MANIFEST).unlink()  # the file's own identity attribute still refuses
    with pytest.raises(ValueError, match=r"mission.partial.h5 was written by a different configuration.*"
                                         r"output.nside: 8 -> 16"):
        run_mission(_cfg(MISSION, "output.nside=16"), out, resume=True, progress=False)
    assert (out / PARTIAL_FILE).exists()


def test_default_identity_tells_two_skies_of_one_name_apart(tmp_path, rng):
    lmax = 8
    n = hp.Alm.getsize(lmax)
    regions = split_regions([SchematicPattern()] * 2, edges=np.radians([10.0]), names=("main", "far"))

    def engine():
        alm = (1e-4 * (rng.normal(size=n) + 1j * rng.normal(size=n))).astype(np.complex128)
        alm[:lmax + 1] = alm[:lmax + 1].real  # m = 0: real
        return HarmonicEngine(Sky(alm=alm, name="random"), regions, HarmonicSettings(lmax, 2, 1e-8, "float64", 1))

    scan = PlanckScan(sample_rate=1.0, spin_period=60.0, pointing_period=600.0, mission_duration=2 * 600.0)
    opts = MissionConfig(chunk_periods=1)
    with pytest.raises(Stop):
        stream_mission(scan, engine(), tmp_path / "m.h5", options=opts, nside=4, progress=False,
                       on_chunk=_stop_after_first_chunk)
    with pytest.raises(ValueError, match="differs in sky_sha256"):
        stream_mission(scan, engine(), tmp_path / "m.h5", options=opts, nside=4, progress=False, resume=True)


# ------------------------------------------------------------------ errors that name the file
def test_atomic_write_error_names_the_file(tmp_path, monkeypatch):
    def disk_full(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(Path, "write_text", disk_full)
    with pytest.raises(OSError, match=rf"cannot write {tmp_path / 'summary.json'}: No space left") as info:
        write_text(tmp_path / "summary.json", "{}")
    assert info.value.errno == errno.ENOSPC
    assert not list(tmp_path.iterdir())  # no temporary file left either
    monkeypatch.undo()
    missing = tmp_path / "gone" / "x.txt"
    with pytest.raises(FileNotFoundError, match=rf"cannot write {missing}"):  # the errno keeps the subclass
        write_text(missing, "a")


def test_mission_write_error_names_the_partial_file(tmp_path, monkeypatch):
    def disk_full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "Can't write data")  # as h5py says it: no file named

    monkeypatch.setattr(stream, "write_chunk", disk_full)
    out = tmp_path / "m"
    with pytest.raises(OSError, match=rf"cannot write {out / PARTIAL_FILE}: Can't write data"):
        run_mission(_cfg(MISSION), out, progress=False)
    assert read_manifest(out)["status"] == "incomplete"


def test_compare_writes_a_manifest(tmp_path, monkeypatch, capsys):
    def fake_comparison(out_dir, **kwargs):  # what run_comparison writes, without its minutes of runs
        out = Path(out_dir)
        (out / "figures").mkdir()
        paths = {"table_md": write_text(out / "comparison.md", "| table |\n"),
                 "fig": write_text(out / "figures" / "fig9.png", "png")}
        return {"paths": paths}

    monkeypatch.setattr(cli, "run_comparison", fake_comparison)
    out = tmp_path / "cmp"
    assert run_main(["-q", "compare", "--out", str(out)]) == 0
    m = read_manifest(out)
    assert m["kind"] == "compare" and m["status"] == "complete" and m["identity"] == {"paper_resolution": False}
    assert m["files"] == [{"path": "comparison.md", "bytes": 10}, {"path": "figures/fig9.png", "bytes": 3}]
    assert run_main(["-q", "compare", "--out", str(out)]) == 2  # a fresh directory only
    assert "not empty" in _error_line(capsys)


def test_interrupted_compare_says_its_directory_is_incomplete(tmp_path, monkeypatch, capsys):
    def interrupted(out_dir, **kwargs):
        write_text(Path(out_dir) / "comparison.md", "| half a table |\n")
        raise KeyboardInterrupt

    monkeypatch.setattr(cli, "run_comparison", interrupted)
    out = tmp_path / "cmp"
    assert run_main(["-q", "compare", "--out", str(out)]) == 130
    err = capsys.readouterr().err.strip()
    assert 'marked incomplete (run.json status "incomplete")' in err and "no partial file" not in err, err
    assert read_manifest(out)["status"] == "incomplete"


# ------------------------------------------------------------------ a run that never began leaves nothing
def test_refused_input_leaves_no_run_directory(tmp_path, capsys, monkeypatch):
    """A run refused after its directory was prepared (an input error raised while simulating, as a zero
    pattern file is) removes the manifest and the directory it created; an empty directory stays, empty;
    a directory emptied by --overwrite stays marked incomplete."""
    def refuse(*args, **kwargs):
        raise ValueError("main.grd: region 'main': the integral of J is 0")

    monkeypatch.setattr(cli, "simulate", refuse)
    out = tmp_path / "run"
    assert _run(out, PAPER) == 2
    assert "main.grd" in _error_line(capsys)
    assert not out.exists()
    out.mkdir()
    assert _run(out, PAPER) == 2
    capsys.readouterr()
    assert out.is_dir() and list(out.iterdir()) == []
    monkeypatch.undo()
    assert _run(out, PAPER, "--no-figures") == 0
    monkeypatch.setattr(cli, "simulate", refuse)
    assert _run(out, PAPER, "--overwrite") == 2
    capsys.readouterr()
    assert [p.name for p in out.iterdir()] == [MANIFEST] and read_manifest(out)["status"] == "incomplete"


def test_fifo_sky_is_refused_by_the_cli_without_blocking(tmp_path):
    """``sky.source`` naming a FIFO: refused in one line, before anything opens it (a child process,
    which would block forever in open())."""
    fifo = tmp_path / "sky.fits"
    os.mkfifo(fifo)
    cmd = [sys.executable, "-m", "gsc_harmonic.cli", "-q", "run", "--out", str(tmp_path / "run"),
           *set_args(PAPER), "--set", f"sky.source={str(fifo)!r}"]
    try:
        res = subprocess.run(cmd, capture_output=True, text=True, timeout=60, env=child_env())
    except subprocess.TimeoutExpired:
        pytest.fail("gsc-harmonic run opened the FIFO and blocked on it")
    assert res.returncode == 2, res.stderr
    err = res.stderr.strip().splitlines()
    assert len(err) == 1 and "sky.fits" in err[0] and "regular file" in err[0], err


def _complete_run(path, kind="paper", identity=None, names=("tod.h5", "maps.fits")):
    """A finished run written by the manifest's own functions: products, then run.json complete."""
    begin_run(path, kind, identity or {"a": 1})
    files = []
    for n in names:
        (path / n).parent.mkdir(parents=True, exist_ok=True)
        (path / n).write_bytes(b"x" * 7)
        files.append(path / n)
    return finish_run(path, read_manifest(path), files)


# ------------------------------------------------------------------ mutation audit: the manifest
def test_finish_run_lists_files_sorted_with_sizes_and_refuses_outside_ones(tmp_path):
    begin_run(tmp_path, "compare", {"a": 1})
    for name, size in (("z.txt", 3), ("figures/b.png", 5), ("a.md", 1)):
        (tmp_path / name).parent.mkdir(exist_ok=True)
        (tmp_path / name).write_bytes(b"x" * size)
    m = finish_run(tmp_path, read_manifest(tmp_path), [tmp_path / "z.txt", tmp_path / "figures/b.png",
                                                        tmp_path / "a.md"])
    # docs/file_formats.md: every product file, {"path", "bytes"}, sorted by path
    expected = [{"path": "a.md", "bytes": 1}, {"path": "figures/b.png", "bytes": 5}, {"path": "z.txt", "bytes": 3}]
    assert m["files"] == expected and json.loads((tmp_path / MANIFEST).read_text())["files"] == expected
    outside = tmp_path.parent / "elsewhere.txt"
    outside.write_text("x")
    with pytest.raises(ValueError, match="is not inside"):
        finish_run(tmp_path, m, [outside])


def test_read_manifest_refuses_another_format_naming_the_file(tmp_path):
    (tmp_path / MANIFEST).write_text(json.dumps({"format": "gsc_harmonic.run/0", "status": "complete"}))
    with pytest.raises(ValueError, match=rf"{tmp_path / MANIFEST}: not a {FORMAT} run manifest .*run/0"):
        read_manifest(tmp_path)


def test_begin_run_keeps_started_only_for_the_same_run(tmp_path):
    old = dict(_complete_run(tmp_path, "mission", {"a": 1}), started="2000-01-01T00:00:00+00:00")
    (tmp_path / MANIFEST).write_text(json.dumps(old))
    m = begin_run(tmp_path, "mission", {"a": 1}, resume=True)  # resuming a complete mission keeps its start
    assert m["started"] == "2000-01-01T00:00:00+00:00" and "resumed" in m and m["status"] == "incomplete"
    (tmp_path / MANIFEST).write_text(json.dumps(old))
    m = begin_run(tmp_path, "mission", {"a": 1})  # a new run over a complete one starts now
    assert m["started"] != old["started"] and "resumed" not in m
    (tmp_path / MANIFEST).write_text(json.dumps(old))
    m = begin_run(tmp_path, "mission", {"a": 2}, resume=True)  # another identity: not the same run
    assert m["started"] != old["started"] and "resumed" not in m


def test_identity_differences_names_keys_present_on_one_side_only():
    old = {"scan": {"alpha_deg": 85.0, "beta_deg": 5.0}}
    new = {"scan": {"alpha_deg": 85.0}, "inputs": {"beam.main": "sha256:ab"}, "threads": 2}
    # keys of the new identity first, then those only in the old one
    assert identity_differences(old, new) == [("inputs.beam.main", "(absent)", "sha256:ab"),
                                              ("threads", "(absent)", 2), ("scan.beta_deg", 5.0, "(absent)")]
    diffs = [(f"k{i}", i, i + 1) for i in range(5)]
    assert describe_differences(diffs, limit=4) == "k0: 0 -> 1, k1: 1 -> 2, k2: 2 -> 3, k3: 3 -> 4, and 1 more"
    assert describe_differences(diffs[:4], limit=4) == "k0: 0 -> 1, k1: 1 -> 2, k2: 2 -> 3, k3: 3 -> 4"


def test_temporary_names_are_hidden_and_numbered():
    # atomic_path's names: ".<name>.tmp-<pid>[suffix]"
    assert is_temporary(".maps.fits.tmp-123") and is_temporary(".maps.fits.tmp-123.fits.gz")
    assert not is_temporary("maps.fits.tmp-123") and not is_temporary(".maps.fits.tmp-") and not is_temporary("a.txt")


# ------------------------------------------------------------------ mutation audit: the run directory
def test_overwrite_refusal_names_four_then_counts_the_rest(tmp_path):
    for name in ("a", "b", "c", "d", "e"):
        (tmp_path / name).write_text("mine")
    with pytest.raises(FileExistsError, match=r"\(a, b, c, d and 1 more\)"):
        prepare_run_dir(tmp_path, kind="paper", identity={}, overwrite=True)
    (tmp_path / "e").unlink()
    with pytest.raises(FileExistsError, match=r"\(a, b, c, d\); refusing"):
        prepare_run_dir(tmp_path, kind="paper", identity={}, overwrite=True)


def test_overwrite_accepts_the_files_its_manifest_lists(tmp_path):
    # a previous run's own listed files (any name) are not foreign; an unlisted one is
    _complete_run(tmp_path, names=("extra.dat", "sub/part.bin", "tod.h5"))
    assert foreign_entries(tmp_path, read_manifest(tmp_path)) == []
    (tmp_path / "sub" / "mine.txt").write_text("mine")
    (tmp_path / "other.dat").write_text("mine")
    assert foreign_entries(tmp_path, read_manifest(tmp_path)) == ["other.dat", "sub/mine.txt"]


def test_overwrite_marks_the_directory_incomplete_before_removing_anything(tmp_path, monkeypatch):
    # docs/file_formats.md: the new run.json (incomplete) is written, then the old entries are removed; a
    # removal that fails half-way must not leave the old "complete" manifest over a half-removed run
    _complete_run(tmp_path, names=("tod.h5", "figures/a.png"))

    def fails(path, *args, **kwargs):
        raise OSError(13, "Permission denied", str(path))

    monkeypatch.setattr(run_dir_module.shutil, "rmtree", fails)
    with pytest.raises(OSError, match="Permission denied"):
        prepare_run_dir(tmp_path, kind="paper", identity={"a": 2}, overwrite=True)
    m = read_manifest(tmp_path)
    assert m["status"] == "incomplete" and m["identity"] == {"a": 2} and "files" not in m


def test_resume_removes_only_stray_temporary_files(tmp_path):
    old = _complete_run(tmp_path, "mission", {"a": 1}, names=("mission.h5",))
    (tmp_path / ".maps.fits.tmp-4242").write_text("left by a killed process")
    (tmp_path / "notes.tmp-1").write_text("not ours")
    prepare_run_dir(tmp_path, kind="mission", identity={"a": 1}, resume=True)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["mission.h5", "notes.tmp-1", MANIFEST]
    m = read_manifest(tmp_path)  # incomplete again; a resumed mission keeps its started and adds resumed
    assert m["status"] == "incomplete" and m["started"] == old["started"] and m["resumed"] >= old["finished"]


def test_resume_is_for_missions_only(tmp_path):
    with pytest.raises(ValueError, match="resume applies to missions only, not to a paper run"):
        prepare_run_dir(tmp_path / "x", kind="paper", identity={}, resume=True)
    assert not (tmp_path / "x").exists()
    _complete_run(tmp_path, "compare", {"a": 1})
    with pytest.raises(ResumeRefusedError, match="not a mission run directory.*compare run's"):
        prepare_run_dir(tmp_path, kind="mission", identity={"a": 1}, resume=True)


def test_abandon_run_dir_removes_only_an_incomplete_lone_manifest(tmp_path):
    d = tmp_path / "new"
    prepare_run_dir(d, kind="paper", identity={})
    assert abandon_run_dir(d, existed=False) and not d.exists()  # the run created it: gone
    prepare_run_dir(d, kind="paper", identity={})
    assert abandon_run_dir(d, existed=True) and d.is_dir() and not any(d.iterdir())  # it existed: kept, empty
    # a complete manifest alone (a finished run with no product files) is a finished run: kept
    finish_run(d, begin_run(d, "compare", {}), [])
    assert not abandon_run_dir(d, existed=False) and read_manifest(d)["status"] == "complete"
    with pytest.raises(OutputDirInUseError):
        prepare_run_dir(d, kind="compare", identity={})


def test_file_sha256_refuses_a_fifo_without_opening_it(tmp_path):
    # a FIFO (or device) given as an input would block open() forever, or never end: refused from its stat
    fifo = tmp_path / "main.grd"
    os.mkfifo(fifo)
    result = {}

    def hash_it():
        try:
            result["value"] = file_sha256(fifo)
        except OSError as exc:
            result["error"] = exc

    t = threading.Thread(target=hash_it, daemon=True)
    t.start()
    t.join(5.0)
    if t.is_alive():  # blocked in open(): release it with a writer, then fail
        os.close(os.open(fifo, os.O_WRONLY | os.O_NONBLOCK))
        t.join(5.0)
        pytest.fail("file_sha256 opened the FIFO")
    assert result["error"].errno == errno.EINVAL and "is not a regular file" in str(result["error"])
    assert str(fifo) in str(result["error"])
