"""Schematic test skies of Burigana et al. (2001), Sect. 3.2.

Three skies whose far-pattern maps have predictable large-scale symmetries:

* :func:`spot_ngp` -- a circular spot centred on the north Galactic pole;
* :func:`slab_ecliptic` -- a slab ``|ecliptic latitude| <= w`` along the ecliptic;
* :func:`slab_galactic` -- a slab ``|galactic latitude| <= w`` along the Galactic plane.

All are returned in the galactic frame (K_RJ, HEALPix RING).  The profile is a
function of one angle ``x`` (angular distance from the pole for the spot,
absolute latitude for the slabs, radians inside the code):

* ``edge_deg == 0`` (default): a sharp top hat, ``amplitude_K`` for
  ``x <= r`` and 0 outside, evaluated at pixel centres;
* ``edge_deg > 0``: a raised-cosine edge of total width ``edge_deg`` centred on
  ``r``: 1 for ``x <= r - e/2``, 0 for ``x >= r + e/2``,
  ``(1 + cos(pi (x - r + e/2) / e)) / 2`` in between.  The integral is the same
  as the sharp top hat's to first order.

By default the Sky is map-defined at ``nside`` (the harmonic engine then sees
``map2alm`` of the pixel values, with the Gibbs ringing of a sharp edge).  With
``fwhm_deg`` the map is smoothed by a Gaussian of that FWHM in harmonic space
and an a_lm-defined Sky at ``lmax = 3 nside - 1`` is returned, so that both
engines see the same band-limited function.

Defaults: ``radius_deg = 5``, ``half_width_deg = 5``, ``amplitude_K = 1``: a few
degrees, resolved by the far-pattern nside (64, pixel ~0.9 deg) of the direct
engine, and well inside the 90-degree scale of the schematic spillover.

A profile that no pixel centre sees is refused (the sky would be 0 K
everywhere): the default spot needs nside >= 16 (4 pixels; the first ring of
pixel centres lies 5.85 deg from the pole at nside 8), the default slabs hold
pixels at every nside (4 of the 12 at nside 1).
"""
from __future__ import annotations

import logging

import healpy as hp
import numpy as np
from numpy.typing import NDArray

from .base import Sky

log = logging.getLogger(__name__)

__all__ = ["spot_ngp", "slab_ecliptic", "slab_galactic", "profile"]


def profile(x: NDArray[np.float64], r: float, edge: float) -> NDArray[np.float64]:
    """Top-hat profile of angle ``x`` with optional raised-cosine edge.

    Parameters
    ----------
    x : numpy.ndarray
        Angle (radians): distance from the spot centre or absolute latitude.
    r : float
        Radius / half-width (radians) at which the profile is 1/2 (edge > 0) or
        drops from 1 to 0 (edge == 0).
    edge : float
        Total width (radians) of the raised-cosine edge; 0 for a sharp edge.

    Returns
    -------
    numpy.ndarray
        Values in [0, 1].
    """
    x = np.asarray(x, dtype=np.float64)
    if edge <= 0.0:
        return (x <= r).astype(np.float64)
    t = np.clip((x - (r - 0.5 * edge)) / edge, 0.0, 1.0)
    return 0.5 * (1.0 + np.cos(np.pi * t))


def _check(nside: int, width_deg: float, amplitude_K: float, edge_deg: float, what: str) -> None:
    if not hp.isnsideok(nside):
        raise ValueError(f"nside must be a positive integer valid for HEALPix RING, not {nside!r}")
    if not (0.0 < width_deg < 180.0):
        raise ValueError(f"{what} must be in (0, 180) deg, not {width_deg!r}")
    if not np.isfinite(amplitude_K):
        raise ValueError(f"amplitude_K must be finite, not {amplitude_K!r}")
    if not (0.0 <= edge_deg <= 2.0 * width_deg) or not np.isfinite(edge_deg):
        raise ValueError(f"edge_deg must be in [0, 2*{what}], not {edge_deg!r}")


def _require_pixels(prof: NDArray[np.float64], nside: int, name: str, what: str, width_deg: float) -> None:
    """Refuse a profile that no pixel centre sees (the sky would be 0 K everywhere, whatever its amplitude)."""
    if not np.any(prof > 0.0):
        raise ValueError(f"{name}: no pixel centre at nside {nside} lies inside {what} = {width_deg:g} deg, so the "
                         f"sky would be 0 K everywhere; raise nside or {what}")


def _finish(m: NDArray[np.float64], nside: int, fwhm_deg: float | None, name: str) -> Sky:
    if fwhm_deg is None:
        return Sky(map=m, name=name)
    if not (fwhm_deg > 0.0 and np.isfinite(fwhm_deg)):
        raise ValueError(f"fwhm_deg must be positive, not {fwhm_deg!r}")
    lmax = 3 * nside - 1
    alm = hp.map2alm(m, lmax=lmax, iter=3, use_pixel_weights=False)
    alm = hp.almxfl(alm, hp.gauss_beam(np.radians(fwhm_deg), lmax=lmax))
    return Sky(alm=alm, name=name)


def _pixel_vectors(nside: int) -> NDArray[np.float64]:
    """Galactic unit vectors of the RING pixel centres, shape (3, npix)."""
    return np.asarray(hp.pix2vec(nside, np.arange(hp.nside2npix(nside))))


def spot_ngp(
    nside: int,
    radius_deg: float = 5.0,
    amplitude_K: float = 1.0,
    *,
    edge_deg: float = 0.0,
    fwhm_deg: float | None = None,
    name: str = "spot_ngp",
) -> Sky:
    """Circular spot centred on the north Galactic pole (b = +90 deg).

    Parameters
    ----------
    nside : int
        HEALPix nside of the map.
    radius_deg : float
        Spot radius (deg), measured from the pole (default 5).
    amplitude_K : float
        Temperature inside the spot (K); 0 outside.
    edge_deg : float
        Raised-cosine edge width (deg); 0 (default) for a sharp edge.
    fwhm_deg : float, optional
        Gaussian smoothing FWHM (deg); if given, an a_lm-defined Sky is returned.
    name : str
        Sky label.

    Returns
    -------
    Sky
        Galactic frame, K.
    """
    _check(nside, radius_deg, amplitude_K, edge_deg, "radius_deg")
    z = _pixel_vectors(nside)[2]
    dist = np.arccos(np.clip(z, -1.0, 1.0))
    prof = profile(dist, np.radians(radius_deg), np.radians(edge_deg))
    _require_pixels(prof, nside, name, "radius_deg", radius_deg)
    return _finish(amplitude_K * prof, nside, fwhm_deg, name)


def slab_galactic(
    nside: int,
    half_width_deg: float = 5.0,
    amplitude_K: float = 1.0,
    *,
    edge_deg: float = 0.0,
    fwhm_deg: float | None = None,
    name: str = "slab_galactic",
) -> Sky:
    """Slab along the Galactic plane, ``|b| <= half_width_deg``.

    Parameters
    ----------
    nside : int
        HEALPix nside of the map.
    half_width_deg : float
        Half width in galactic latitude (deg, default 5).
    amplitude_K : float
        Temperature inside the slab (K); 0 outside.
    edge_deg : float
        Raised-cosine edge width (deg); 0 (default) for a sharp edge.
    fwhm_deg : float, optional
        Gaussian smoothing FWHM (deg); if given, an a_lm-defined Sky is returned.
    name : str
        Sky label.

    Returns
    -------
    Sky
        Galactic frame, K.
    """
    _check(nside, half_width_deg, amplitude_K, edge_deg, "half_width_deg")
    z = _pixel_vectors(nside)[2]
    absb = np.abs(np.arcsin(np.clip(z, -1.0, 1.0)))
    prof = profile(absb, np.radians(half_width_deg), np.radians(edge_deg))
    _require_pixels(prof, nside, name, "half_width_deg", half_width_deg)
    return _finish(amplitude_K * prof, nside, fwhm_deg, name)


def slab_ecliptic(
    nside: int,
    half_width_deg: float = 5.0,
    amplitude_K: float = 1.0,
    *,
    edge_deg: float = 0.0,
    fwhm_deg: float | None = None,
    name: str = "slab_ecliptic",
) -> Sky:
    """Slab along the ecliptic plane, ``|beta| <= half_width_deg``, as a galactic map.

    The ecliptic latitude beta of each galactic pixel centre is computed with
    ``healpy.Rotator(coord=["G", "E"])`` (the package's E<->G convention).

    Parameters
    ----------
    nside : int
        HEALPix nside of the map.
    half_width_deg : float
        Half width in ecliptic latitude (deg, default 5).
    amplitude_K : float
        Temperature inside the slab (K); 0 outside.
    edge_deg : float
        Raised-cosine edge width (deg); 0 (default) for a sharp edge.
    fwhm_deg : float, optional
        Gaussian smoothing FWHM (deg); if given, an a_lm-defined Sky is returned.
    name : str
        Sky label.

    Returns
    -------
    Sky
        Galactic frame, K.
    """
    _check(nside, half_width_deg, amplitude_K, edge_deg, "half_width_deg")
    vec_g = _pixel_vectors(nside)
    vec_e = np.asarray(hp.Rotator(coord=["G", "E"])(vec_g))
    absbeta = np.abs(np.arcsin(np.clip(vec_e[2], -1.0, 1.0)))
    prof = profile(absbeta, np.radians(half_width_deg), np.radians(edge_deg))
    _require_pixels(prof, nside, name, "half_width_deg", half_width_deg)
    return _finish(amplitude_K * prof, nside, fwhm_deg, name)
