"""Allowed values of the configuration's enumerated keys, and the file-name endings it accepts."""
from __future__ import annotations

__all__ = [
    "PATTERNS",
    "COPOL_AXES",
    "SKY_SOURCES",
    "POL_CONVENTIONS",
    "FILL_RULES",
    "SKY_MIN_NSIDE",
    "FITS_SUFFIXES",
    "GRASP_SUFFIXES",
    "COORDS",
    "ENGINE_KINDS",
    "SCAN_PRESETS",
    "AXIS_MOTIONS",
    "COMPRESSIONS",
    "PRECISIONS",
    "DEFAULT_REGION_NAMES",
    "GRASP_FILE_KEYS",
]

#: Built-in antenna patterns (``beam.pattern``).
PATTERNS: tuple[str, ...] = ("reference", "schematic", "gaussian")
#: Co-polar axis of the Ludwig-3 fields in a user's GRASP files (``beam.copol``; docs/conventions.md #30-#38).
COPOL_AXES: tuple[str, ...] = ("x", "y")
#: Built-in skies (``sky.source``); anything else must be a FITS path.  ``galaxy30_pol`` and ``cmb_pol``
#: are polarized (T, Q, U).
SKY_SOURCES: tuple[str, ...] = ("spot_ngp", "slab_ecliptic", "slab_galactic", "galaxy30", "galaxy30_pol", "cmb_pol")
#: Q/U sign conventions of a FITS sky without a POLCCONV keyword (``sky.pol_convention``).
POL_CONVENTIONS: tuple[str, ...] = ("COSMO", "IAU")
#: What a FITS sky's NaN, inf and UNSEEN pixels become (``sky.fill``): ``"none"`` refuses them.
FILL_RULES: tuple[str, ...] = ("none", "mean", "zero")
_GALAXY_LOW_NSIDE = ("below it the band limit 3 nside - 1 cuts the Galactic disk so hard that the map rings below "
                     "0 K for every seed (measured in gsc_harmonic.sky.galaxy)")
#: Smallest ``sky.nside`` of a built-in sky, and why (a sky not listed is valid from nside 1: the slabs hold
#: pixels at every nside and cmb_pol's a_lm are finite from lmax = 2).
SKY_MIN_NSIDE: dict[str, tuple[int, str]] = {
    "galaxy30": (16, _GALAXY_LOW_NSIDE),
    "galaxy30_pol": (16, _GALAXY_LOW_NSIDE),
    "spot_ngp": (16, "the 5-degree spot around the pole holds no pixel centre below it: the sky would be 0 K"),
}
#: File-name endings accepted as a FITS sky map (case-insensitive).
FITS_SUFFIXES: tuple[str, ...] = (".fits", ".fits.gz", ".fit")
#: File-name endings accepted as a GRASP pattern file (case-insensitive).
GRASP_SUFFIXES: tuple[str, ...] = (".grd", ".cut")
#: Frames a FITS map may be given in (``sky.coord``).
COORDS: tuple[str, ...] = ("G", "E", "C")
#: Engines computing the region streams (``engine.kind``).
ENGINE_KINDS: tuple[str, ...] = ("harmonic", "direct")
#: Scanning strategies (``scan.preset``).
SCAN_PRESETS: tuple[str, ...] = ("paper", "planck")
#: Spin-axis motion of the planck preset (``scan.axis_motion``).
AXIS_MOTIONS: tuple[str, ...] = ("stepped", "continuous")
#: HDF5 compression of the mission's time-ordered data (``mission.compression``).
COMPRESSIONS: tuple[str, ...] = ("auto", "gzip", "lzf", "none")
#: Floating-point precisions (``engine.precision``, ``mission.tod_precision``).
PRECISIONS: tuple[str, ...] = ("float64", "float32")
#: Built-in region labels, also the names of the per-region GRASP file keys.
DEFAULT_REGION_NAMES: tuple[str, ...] = ("main", "intermediate", "far")
#: Names of the BeamConfig keys holding a user's GRASP file per region.
GRASP_FILE_KEYS: tuple[str, ...] = DEFAULT_REGION_NAMES


def _is_fits_path(source: str) -> bool:
    """True when ``source`` ends like a FITS file (:data:`FITS_SUFFIXES`, any case)."""
    return source.lower().endswith(FITS_SUFFIXES)
