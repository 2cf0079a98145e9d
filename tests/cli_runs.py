"""Helpers shared by ``test_cli.py`` and ``test_pipeline.py``: small CLI runs and output checks.

Every run here is tiny (6 rings x 12 samples).  The shared harmonic run is made
once per test session (:func:`shared_run`) and read by both test files; tests
that need to modify an output directory copy it first.
"""
from __future__ import annotations

import contextlib
import hashlib
import json
import logging
import os
import subprocess
import sys
from pathlib import Path
from typing import Sequence

#: Rings x samples of every small run: n_s != n_p, so a transposed array is caught.
N_SPIN, N_SAMPLES = 6, 12
#: Output nside of the shared run: coarse enough that some pixels get several samples
#: (so the co-added "mean per pixel" differs from a plain copy of one sample).
OUT_NSIDE = 4

#: The shared small run.  The sizes are chosen so that this very run also meets the
#: harmonic-vs-direct agreement the project requires (<= 1e-3 of each region's peak |G|).
#: With sky.nside = 32, lmax = [63, 63, 31], kmax = [4, 8, 8], direct_nside =
#: [256, 128, 32] the two engines differ by 16 % / 6 % / 1 % of the peak (main /
#: intermediate / far, 12 x 12 samples).  What it takes:
#:
#: * ``sky.nside = 16``: the synthetic Galaxy is then band-limited at
#:   3 * 16 - 1 = 47, and ``engine.lmax = 47`` for every region sees the *whole* sky
#:   (the harmonic engine truncates the sky at each region's lmax, the direct engine
#:   sums the full map).  For a band-limited sky the beam's l > lmax content does not
#:   matter, so the harmonic result is then exact up to epsilon.
#: * ``engine.kmax = [8, 47, 47]``: with kmax = lmax the beam's azimuthal expansion
#:   is complete for l <= lmax, so the intermediate and far regions (asymmetric:
#:   spillover lobes) are exact; the main beam is nearly symmetric (kmax = 8 suffices).
#: * ``engine.direct_nside = [512, 2048, 64]``: the direct pixel sum is then the less
#:   accurate engine.  The intermediate region is dominated by the steep main-beam
#:   tail just outside 1.2 deg (e-folding ~3', one pixel at nside 1024), where the
#:   centre-point pixel rule is biased low (the integrand is convex); the edge
#:   refinement only helps within one pixel of the edge.  Measured on this scan:
#:   7.1e-3 / 5.8e-3 / 3.0e-3 / 7.5e-4 of the peak at nside 256 / 512 / 1024 / 2048.
#:   Main: 9e-5 at 512 (2.4e-3 at 256); far: 2.2e-4 at 64 (1.25e-3 at 32).
SMALL_SETTINGS: tuple[str, ...] = (
    f"scan.n_spin={N_SPIN}",
    f"scan.n_samples={N_SAMPLES}",
    "engine.lmax=[47,47,47]",
    "engine.kmax=[8,47,47]",
    "sky.nside=16",
    f"output.nside={OUT_NSIDE}",
    "engine.direct_nside=[512,2048,64]",
)

REGIONS = ("main", "intermediate", "far")
PRODUCT_FILES = {"config.toml", "tod.h5", "maps.fits", "summary.json"}


def set_args(settings: Sequence[str] = SMALL_SETTINGS) -> list[str]:
    """``--set`` arguments for ``settings``."""
    out: list[str] = []
    for s in settings:
        out += ["--set", s]
    return out


def script() -> list[str]:
    """The installed ``gsc-harmonic`` console script (next to the running interpreter)."""
    exe = Path(sys.executable).parent / "gsc-harmonic"
    if exe.exists():
        return [str(exe)]
    return [sys.executable, "-m", "gsc_harmonic.cli"]  # pragma: no cover - not installed as a script


def child_env() -> dict[str, str]:
    env = dict(os.environ)
    env["MPLBACKEND"] = "Agg"
    env["PYTHONUNBUFFERED"] = "1"
    return env


def run_script(args: Sequence[str], *, cwd: str | os.PathLike | None = None,
               timeout: float = 120.0) -> subprocess.CompletedProcess:
    """Run the console script in a subprocess and capture its output."""
    return subprocess.run(script() + list(args), cwd=cwd, env=child_env(), capture_output=True,
                          text=True, timeout=timeout)


@contextlib.contextmanager
def _restore_package_logger():
    """``cli.main`` configures the ``gsc_harmonic`` logger; undo that after an in-process call."""
    pkg = logging.getLogger("gsc_harmonic")
    hp_log = logging.getLogger("healpy")
    saved = (list(pkg.handlers), pkg.level, pkg.propagate, hp_log.level)
    try:
        yield
    finally:
        pkg.handlers[:] = saved[0]
        pkg.setLevel(saved[1])
        pkg.propagate = saved[2]
        hp_log.setLevel(saved[3])


def run_main(args: Sequence[str]) -> int:
    """``gsc_harmonic.cli.main(args)`` in this process (saves the interpreter start-up)."""
    from gsc_harmonic.cli import main

    with _restore_package_logger():
        return main(list(args))


_SHARED: dict[str, Path] = {}


def shared_run(tmp_path_factory) -> Path:
    """Output directory of the shared small harmonic run (with figures), made once per session."""
    if "harmonic" not in _SHARED:
        out = tmp_path_factory.mktemp("shared_run") / "out"
        rc = run_main(["-q", "run", "--out", str(out), *set_args()])
        if rc != 0:
            raise RuntimeError(f"the shared small run failed with exit code {rc}")
        _SHARED["harmonic"] = out
    return _SHARED["harmonic"]


def expected_config():
    """The RunConfig of the shared run, built without the CLI."""
    from gsc_harmonic.config import RunConfig, apply_overrides

    return apply_overrides(RunConfig(), list(SMALL_SETTINGS))


def tree_digest(directory: Path) -> dict[str, str]:
    """Relative path -> sha256 of every file below ``directory``."""
    return {str(p.relative_to(directory)): hashlib.sha256(p.read_bytes()).hexdigest()
            for p in sorted(directory.rglob("*")) if p.is_file()}


def temporaries(directory: Path) -> list[Path]:
    """Files left by an atomic write (``.<name>.tmp-<pid>...``) anywhere below ``directory``."""
    return [p for p in directory.rglob("*") if ".tmp-" in p.name]


_PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
_PNG_END = b"IEND\xaeB`\x82"


def assert_complete_product(path: Path) -> None:
    """Fail unless ``path`` is a whole, loadable product file of a run."""
    import h5py
    import healpy as hp

    from gsc_harmonic.config import load_config

    name = path.name
    if name == "config.toml":
        load_config(path)
    elif name == "tod.h5":
        with h5py.File(path, "r") as f:
            for group in ("pointing", "signal"):
                for ds in f[group].values():
                    ds[()]
            assert "config" in f.attrs
    elif name == "maps.fits":
        cols = hp.read_map(path, field=None, dtype=None)
        assert len(cols) >= 2
    elif name in ("summary.json", "run.json"):
        json.loads(path.read_text(encoding="utf-8"))
    elif name.endswith(".png"):
        data = path.read_bytes()
        assert data.startswith(_PNG_MAGIC) and data.endswith(_PNG_END), f"{path}: truncated PNG"
    else:
        raise AssertionError(f"unexpected file {path}")
