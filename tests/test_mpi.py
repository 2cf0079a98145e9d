"""MPI scale-out: ``mpirun -n 2 gsc-harmonic run`` writes the same products as a serial run.

Needs mpi4py and an MPI launcher (CI installs ``mpi4py`` and ``mpich`` from PyPI);
skipped, with the reason shown, otherwise, unless the environment variable
``GSC_REQUIRE_MPI`` is set (CI sets it): then a missing one fails the test.  The
launcher is the first ``mpiexec``/``mpirun`` on PATH, else the one beside the
interpreter.  Each test also checks the run recorded two ranks: a launcher that
starts two serial copies writes the serial products too, and must not pass.
"""
import importlib.util
import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import h5py
import healpy as hp
import numpy as np
import pytest

ARGS = ["--set", "scan.n_spin=12", "--set", "scan.n_samples=24", "--set", "engine.lmax=[63,63,31]",
        "--set", "engine.kmax=[4,8,8]", "--set", "sky.nside=32", "--set", "output.nside=8", "--no-figures"]


def _missing(reason):
    """Skip the test, or fail it where ``GSC_REQUIRE_MPI`` is set (CI: MPI is installed there)."""
    if os.environ.get("GSC_REQUIRE_MPI"):
        pytest.fail(f"{reason}, and GSC_REQUIRE_MPI is set")
    pytest.skip(reason)


def _launcher():
    if importlib.util.find_spec("mpi4py") is None:
        _missing("mpi4py not installed (pip install '.[mpi]' mpich)")
    path = os.pathsep.join([os.environ.get("PATH", ""), str(Path(sys.executable).parent)])
    for name in ("mpiexec", "mpirun"):
        found = shutil.which(name, path=path)
        if found:
            return found
    _missing("no mpiexec/mpirun found")


def _ranks(run_dir):
    """The number of MPI ranks a run's summary.json records.

    A mission records ``mpi_ranks`` (1 when serial); a paper run records
    ``timings_s.mpi_ranks`` only when it ran on several ranks (absent: one).
    """
    s = json.loads((run_dir / "summary.json").read_text())
    return int(s["mpi_ranks"] if "mpi_ranks" in s else s["timings_s"].get("mpi_ranks", 1))


def _cli():
    return [sys.executable, "-m", "gsc_harmonic.cli"]


def _run_parallel_and_serial(tmp_path, args):
    """``gsc-harmonic run`` under ``mpirun -n 2`` into tmp_path/mpi and serially into tmp_path/serial."""
    mpiexec = _launcher()
    env = dict(os.environ, OMP_NUM_THREADS="1")
    par, ser = tmp_path / "mpi", tmp_path / "serial"
    for cmd, out in (([mpiexec, "-n", "2", *_cli()], par), (_cli(), ser)):
        r = subprocess.run([*cmd, "-q", "run", "--out", str(out), *args], env=env, capture_output=True, text=True,
                           timeout=300, check=False)
        assert r.returncode == 0, r.stderr
    # the parallel run really ran on two ranks (not two serial copies writing the same products)
    assert (_ranks(par), _ranks(ser)) == (2, 1)
    return par, ser


def test_mpirun_two_ranks_matches_serial(tmp_path):
    par, ser = _run_parallel_and_serial(tmp_path, ARGS)
    with h5py.File(par / "tod.h5") as a, h5py.File(ser / "tod.h5") as b:
        assert float(a.attrs["nside"]) == float(b.attrs["nside"])
        for name in ("pointing/theta", "pointing/phi", "pointing/psi", "pointing/pixel"):
            np.testing.assert_array_equal(a[name][:], b[name][:])
        assert set(a["signal"]) == set(b["signal"]) == {"main", "intermediate", "far"}
        for k in a["signal"]:
            # every sample is computed by the same code on the same inputs; only the split differs
            np.testing.assert_allclose(a["signal"][k][:], b["signal"][k][:], rtol=1e-12, atol=0)
    for i in range(4):
        np.testing.assert_allclose(hp.read_map(par / "maps.fits", field=i), hp.read_map(ser / "maps.fits", field=i),
                                   rtol=1e-12)


def test_mpirun_two_ranks_paper_run_with_three_polarized_detectors_matches_serial(tmp_path):
    args = [*ARGS, "--set", "scan.detector_names=['a', 'b', 'c']", "--set", "scan.detector_psi_pol_deg=[0, 60, 120]"]
    par, ser = _run_parallel_and_serial(tmp_path, args)
    with h5py.File(par / "tod.h5") as a, h5py.File(ser / "tod.h5") as b:
        assert list(a["signal"]) == ["a", "b", "c"]
        for d in ("a", "b", "c"):
            np.testing.assert_array_equal(a[f"pointing/{d}/psi"][:], b[f"pointing/{d}/psi"][:])
            for k in a[f"signal/{d}"]:
                np.testing.assert_allclose(a[f"signal/{d}/{k}"][:], b[f"signal/{d}/{k}"][:], rtol=1e-12, atol=0)
    cols = hp.read_map(ser / "maps.fits", field=None, dtype=None)
    assert len(cols) == 3 * 3 + 1
    for i in range(len(cols)):
        np.testing.assert_allclose(hp.read_map(par / "maps.fits", field=i), hp.read_map(ser / "maps.fits", field=i),
                                   rtol=1e-10)


MISSION = ["--set", "scan.preset=\"planck\"", "--set", "scan.sample_rate_hz=1.0",
           "--set", "scan.pointing_period_s=600.0",
           "--set", f"scan.mission_days={7 * 600 / 86400!r}", "--set", "mission.chunk_periods=2",
           "--set", "beam.pattern=\"schematic\"", "--set", "sky.nside=16", "--set", "engine.lmax=[16,16,16]",
           "--set", "engine.kmax=[2,4,4]", "--set", "output.nside=8", "--set", "engine.nthreads=1"]


@pytest.mark.parametrize("reuse", ["false", "true"])
def test_mpirun_two_ranks_mission_matches_serial(tmp_path, reuse):
    # 7 periods in 4 chunks: rank 0 computes chunks 0 and 2, rank 1 chunks 1 and 3; rank 0 commits
    # them in order, so every dataset is the serial run's bit for bit.  The default detectors are the
    # four polarized 30 GHz radiometers: the I, Q, U state and maps too
    args = [*MISSION, "--set", f"mission.ring_set_reuse={reuse}", "--set", "mission.write_pointing=true"]
    par, ser = _run_parallel_and_serial(tmp_path, args)
    assert not (par / "mission.partial.h5").exists()
    assert json.loads((par / "summary.json").read_text())["mpi_ranks"] == 2  # the mission's own record
    names = []
    with h5py.File(par / "mission.h5") as a, h5py.File(ser / "mission.h5") as b:
        assert a.attrs["complete"] and a.attrs["chunks_done"] == a.attrs["n_chunks"] == 4
        b.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        assert {"signal/LFI28S/far", "maps/coadd/main", "pointing/LFI27M/pixel", "maps/coadd_iqu/main",
                "state/pol_ata", "state/pol_atd"} <= set(names)
        for n in names:
            np.testing.assert_array_equal(a[n][()], b[n][()], err_msg=n)
    cols = hp.read_map(ser / "maps.fits", field=None, dtype=None)
    assert len(cols) == 3 * 3 + 1  # main_I, main_Q, main_U, ..., hits
    for i in range(len(cols)):
        np.testing.assert_array_equal(hp.read_map(par / "maps.fits", field=i), hp.read_map(ser / "maps.fits", field=i))


def test_mpirun_two_ranks_one_pass_mission_matches_serial(tmp_path):
    # maps only at 1.0123 Hz (607.38 samples per period: the phases never repeat): the one-pass bin stage
    # on each rank; its sums do not depend on who computes a chunk, so every dataset is the serial run's bits
    args = [*MISSION, "--set", "scan.sample_rate_hz=1.0123", "--set", "mission.ring_set_reuse=true",
            "--set", "mission.write_tod=false"]
    par, ser = _run_parallel_and_serial(tmp_path, args)
    names = []
    with h5py.File(par / "mission.h5") as a, h5py.File(ser / "mission.h5") as b:
        assert '"method": "fft_x16_lagrange6"' in a.attrs["circle_resampling"]
        assert a.attrs["complete"] and a.attrs["chunks_done"] == a.attrs["n_chunks"] == 4
        b.visititems(lambda n, o: names.append(n) if isinstance(o, h5py.Dataset) else None)
        assert {"maps/coadd/main", "maps/coadd_iqu/main", "state/pol_ata"} <= set(names)
        assert not any(n.startswith(("signal/", "pointing/")) for n in names)
        for n in names:
            np.testing.assert_array_equal(a[n][()], b[n][()], err_msg=n)
