"""The reference pattern written to GRASP files on the paper's grids, and read back.

Paper Sect. 3.1: the main beam on a uv grid with du = dv = 0.0005,
the intermediate pattern on polar cuts with dtheta' = 0.1 deg, dphi' = 10 deg, and
the far pattern on polar cuts with dtheta' = 0.5 deg, dphi' = 10 deg.  A run with
``beam.pattern = "reference"`` writes these files and reads them back through
the same readers a user's files go through, so the engines see the reference
pattern exactly as they would see a real GRASP pattern (bilinear on its grid).

The files hold the pattern's Ludwig-3 fields (ICOMP = 3, x co-polar: read them with
``copol = "x"``) when it has them (:meth:`~gsc_harmonic.beams.reference.ReferencePattern.fields`),
with the power at every node bit for bit that of the unpolarized split co = sqrt(J), cx = 0
(:func:`gsc_harmonic.beams.grasp_sampling.matched_fields`): intensity results do not
depend on the cross-polar field.
"""
from __future__ import annotations

import logging
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from .base import Pattern
from .grasp_sampling import sample_cut, sample_uv_grd
from .gridded import pattern_from_grasp
from .reference import ReferencePattern

log = logging.getLogger(__name__)

__all__ = ["REFERENCE_FILES", "REFERENCE_COVERAGE_DEG", "write_reference_grasp", "read_reference_patterns",
           "check_reference_edges"]

#: file name per region, and its grid (paper Sect. 3.1)
REFERENCE_FILES = {
    "main": "main.grd",
    "intermediate": "intermediate.cut",
    "far": "far.cut",
}
MAIN_DU = 0.0005            #: uv step of the main-beam grid
MAIN_UMAX = 0.035           #: half-width of the uv grid (sin 2.0 deg): covers theta <= ~2 deg
INTERMEDIATE_DTHETA_DEG = 0.1
INTERMEDIATE_THETA_MAX_DEG = 10.0
FAR_DTHETA_DEG = 0.5
CUT_DPHI_DEG = 10.0
#: largest beam-frame colatitude (deg) each file covers at every azimuth (main: the circle |u| <= MAIN_UMAX)
REFERENCE_COVERAGE_DEG = {
    "main": float(np.degrees(np.arcsin(MAIN_UMAX))),
    "intermediate": INTERMEDIATE_THETA_MAX_DEG,
    "far": 180.0,
}


def check_reference_edges(edges_deg: Sequence[float], what: str = "edges_deg") -> tuple[float, float]:
    """Check region edges for the three reference files, before anything is written.

    Parameters
    ----------
    edges_deg : sequence of float
        Edges main|intermediate and intermediate|far, degrees of beam-frame colatitude.
    what : str
        Name of the option in the error message (e.g. ``"--edges-deg"``).

    Returns
    -------
    tuple of float
        The two edges (degrees).

    Raises
    ------
    ValueError
        Unless there are exactly two edges (one file per region: main, intermediate, far),
        strictly increasing in (0, 180) deg, each region inside its file's coverage
        (:data:`REFERENCE_COVERAGE_DEG`).
    """
    e = [float(x) for x in edges_deg]
    if len(e) != 2:
        raise ValueError(f"{what}: the reference pattern's files {', '.join(REFERENCE_FILES.values())} need exactly "
                         f"two region edges (main|intermediate, intermediate|far), got {len(e)}: {e}")
    if not (np.all(np.isfinite(e)) and 0.0 < e[0] < e[1] < 180.0):
        raise ValueError(f"{what}: region edges must be strictly increasing in (0, 180) deg, got {e}")
    for edge, name in zip(e, ("main", "intermediate")):
        if edge > REFERENCE_COVERAGE_DEG[name]:
            raise ValueError(f"{what}: edge {edge:g} deg is beyond {REFERENCE_FILES[name]}, which covers "
                             f"theta <= {REFERENCE_COVERAGE_DEG[name]:.6g} deg")
    return e[0], e[1]


def write_reference_grasp(directory: str | Path, pattern: Pattern | None = None) -> dict[str, Path]:
    """Write ``main.grd``, ``intermediate.cut``, ``far.cut`` of the reference pattern.

    Parameters
    ----------
    directory : path
        Created if needed; files are written atomically.
    pattern : Pattern, optional
        Pattern to sample (default :class:`ReferencePattern`); its ``fields(theta, phi)``
        (Ludwig-3, x co-polar), if it has them, give the cross-polar field written.

    Returns
    -------
    dict
        Region name -> file path.
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    pattern = pattern or ReferencePattern()
    fn = pattern.power
    fields = getattr(pattern, "fields", None)
    paths = {k: d / v for k, v in REFERENCE_FILES.items()}
    sample_uv_grd(fn, paths["main"], MAIN_DU, MAIN_UMAX, field_fn=fields,
                  header=["gsc_harmonic reference pattern (stand-in for the ESA 30 GHz carrier configuration)",
                          "main beam, uv grid du = dv = 0.0005 (Burigana et al. 2001, Sect. 3.1); ICOMP 3, x co-polar"])
    sample_cut(fn, paths["intermediate"], INTERMEDIATE_DTHETA_DEG, CUT_DPHI_DEG, INTERMEDIATE_THETA_MAX_DEG,
               header="gsc_harmonic reference pattern, intermediate cuts dtheta'=0.1 deg", field_fn=fields)
    sample_cut(fn, paths["far"], FAR_DTHETA_DEG, CUT_DPHI_DEG, 180.0,
               header="gsc_harmonic reference pattern, far cuts dtheta'=0.5 deg", field_fn=fields)
    log.info("reference pattern written to %s", d)
    return paths


def read_reference_patterns(paths: dict[str, Path]) -> dict[str, Pattern]:
    """Read the files of :func:`write_reference_grasp` back as (polarized) patterns on their native grids.

    Parameters
    ----------
    paths : dict
        Region name -> file path (x co-polar Ludwig-3 fields).

    Returns
    -------
    dict
        Region name -> :class:`~gsc_harmonic.beams.base.Pattern`.
    """
    return {name: pattern_from_grasp(p, name=f"reference {Path(p).name}", copol="x") for name, p in paths.items()}
