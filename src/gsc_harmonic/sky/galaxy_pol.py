"""Synthetic polarized 30 GHz Galaxy: galaxy30's T plus synchrotron-like Q, U (K_RJ, galactic, COSMO).

``sky.source = "galaxy30_pol"``.  T is :func:`gsc_harmonic.sky.galaxy.galaxy30`
bit for bit (same seed, same parameters); Q and U are added on top.  Q, U are in
the HEALPix COSMO convention (healpy's): with the polarization angle gamma
counted from the local e_theta toward e_phi, ``Q + iU = P exp(2 i gamma)``
(docs/conventions.md #21, #24).

Model
-----
Each intensity component c of galaxy30 (:func:`~gsc_harmonic.sky.galaxy.galaxy_components`,
before smoothing, at ``nside_model = 2 nside``) emits a polarized intensity

    P_c(n) = f_c A_c comp_c(n) g_c(n) M_f(n),     Q + iU = sum_c P_c exp(2 i (gamma_c(n) + dgamma(n)))

* **fractions** f_c (:class:`GalaxyPolParams`): the thin disk (free-free with
  some synchrotron) and the bulge a few per cent, the thick synchrotron disk
  and the halo more, Loop I / the North Polar Spur most; the bright (HII)
  regions are free-free and unpolarized (f = 0);
* **coherent angle**: the E-vector is perpendicular to the sky projection of a
  uniform local magnetic field B (in the Galactic plane, toward
  ``l = field_l_deg``), and the polarized intensity scales with the projected
  field, ``g = |B_perp|^2 = sin^2(angle between n and B)``: polarization
  perpendicular to the plane along the disk, fading toward l = field_l_deg and
  field_l_deg + 180 deg, where B lies along the line of sight; on Loop I the
  field is compressed along the shell, so its E-vector points radially to the
  loop's centre (g = 1);
* **turbulence**: a Gaussian random angle field dgamma (rms ``angle_rms_deg``) and a
  log-normal fraction modulation ``M_f = exp(eps h - eps^2/2)``
  (``eps = frac_eps``), h and dgamma unit-shape Gaussian fields with
  ``C_l ~ l^turb_slope`` (slope -2, i.e. equal variance per octave of l) for
  ``l >= turb_lmin``, drawn from ``numpy.random.default_rng((seed, 1))``: a
  stream apart from the T field's ``default_rng(seed)``, so T does not change.
  Each is scaled to unit rms over ``l <= min(lmax, 383)`` (the calibrated band), so
  that a sky finer than nside 128 (``sky.fwhm_arcmin``) keeps the calibrated a_lm
  and continues the same law to ``3 nside - 1``, as galaxy30's random field does.

Q, U are expanded with ``healpy.map2alm(pol=True)`` (3 iterations) into E, B
a_lm up to ``lmax``, multiplied by the spin-2 Gaussian beam
(``healpy.gauss_beam(pol=True)``, ``fwhm_deg``: 1.2 deg unless ``sky.fwhm_arcmin`` says) and returned with galaxy30's T
as an a_lm-defined (3, nalm) :class:`~gsc_harmonic.sky.base.Sky`.

Calibration (published numbers, 30 GHz)
---------------------------------------
Synchrotron dominates the polarized sky below ~50 GHz.  The fractions were
set by hand, at nside 128 and seed 1234, so that the polarization fraction
p = P / T of the smoothed maps matches:

* Kogut et al. 2007 (ApJ 665, 355; WMAP 3-yr foreground polarization, 23 GHz):
  the synchrotron polarization fraction is 2-4 % in the Galactic plane and
  rises to over 20 % at high latitude, with the North Polar Spur more
  polarized than the diffuse emission.  Here: median p at |b| < 5 deg within
  2-4 %, median p at |b| > 30 deg about 15 % with its 90th percentile above
  20 %, and p on the Spur above the high-latitude median (:data:`POL_TARGETS`;
  ``tests/test_sky_pol.py`` holds them).
* The polarized intensity then follows from galaxy30's T (the paper's Galaxy,
  median T = 0.1 mK).  It is of order 10 uK at high latitude, the order of the
  polarized synchrotron at 30 GHz seen by WMAP and Planck (WMAP K band scaled
  with the spectral index below), approximately: this module is not fitted to
  those maps, and along the plane its P (~10-100 uK) is lower than the real
  inner Galaxy's, as galaxy30's T there is at most 2.5 mK.

Measured at nside 128 (:func:`polarization_statistics`):

===========================================  ==============  ==========================
statistic                                    seed 1234       seeds 1-6
===========================================  ==============  ==========================
median p = P/T, abs(b) < 5 deg               3.3 %           2.8-3.7 %
median p, abs(b) > 30 deg                    15.3 %          14.4-15.6 %
90th percentile of p, abs(b) > 30 deg        23.8 %          20.6-23.9 %
median p on the Spur (Loop I ridge, b > 30)  20.9 %          15.3-24.0 %
median P, abs(b) > 30 deg                    11.6 uK         11.1-11.8 uK
median P, abs(b) < 5 deg                     13.3 uK         12.3-15.3 uK
max P                                        67 uK           60-88 uK
E-vector within 30 deg of the meridian,      99 %            94-100 %
abs(b) < 3 deg, P above its median there
===========================================  ==============  ==========================

Not calibrated: the angular power spectra.  Measured (seed 1234, 20 <= l < 150):
C_l^EE ~ l^-2.9, C_l^BB ~ l^-2.8, BB/EE = 0.8.

Frequency scaling: the model is a 30 GHz sky.  A polarized amplitude A at 23 GHz
(WMAP K band) corresponds to A (30/23)^beta_s at 30 GHz, with the polarized
synchrotron spectral index beta_s = -3.0 (:data:`BETA_SYNCHROTRON`): Fuskeland
et al. 2014 (ApJ, WMAP 9-yr maps) find -2.99 +- 0.01 over the full sky between 23 and
33 GHz, Planck 2018 results IV (A&A 641, A4) -3.1 +- 0.1, Kogut et
al. 2007 -3.2; (30/23)^-3 = 0.45.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass

import healpy as hp
import numpy as np
from numpy.typing import NDArray

from .base import Sky
from .galaxy import CALIBRATION_LMAX, Galaxy30Params, _unit, galaxy30_parts
from .random import alm_rms, gaussian_alm

log = logging.getLogger(__name__)

__all__ = ["GalaxyPolParams", "POL_TARGETS", "BETA_SYNCHROTRON", "galaxy30_pol", "galaxy30_pol_maps",
           "polarization_statistics"]

#: Polarized synchrotron spectral index (antenna temperature, T ~ nu^beta), see the module docstring.
BETA_SYNCHROTRON: float = -3.0

#: Calibration targets (fractions; K for amplitudes) with the windows ``tests/test_sky_pol.py`` allows.
POL_TARGETS: dict[str, tuple[float, float]] = {
    "frac_median_plane": (0.02, 0.04),        # Kogut et al. 2007: 2-4 % in the plane
    "frac_median_high": (0.10, 0.20),         # rising toward high latitude ...
    "frac_p90_high": (0.20, 0.45),            # ... "to over 20 %" there
    "P_median_high_K": (5.0e-6, 30.0e-6),     # order 10 uK at 30 GHz (approximately)
}


@dataclass(frozen=True)
class GalaxyPolParams:
    """Parameters of the polarized Galaxy (fractions, deg).

    The defaults are the calibrated values (module docstring).

    Attributes
    ----------
    thin_frac, thick_frac, halo_frac, loop_frac, bulge_frac, regions_frac : float
        Polarization fraction f_c of each galaxy30 component, in [0, 0.75]
        (0.75: the synchrotron maximum for a uniform field).
    field_l_deg : float
        Galactic longitude (deg) toward which the uniform field of the coherent
        pattern points (in the plane).
    angle_rms_deg : float
        Rms (deg) of the turbulent angle field dgamma.
    frac_eps : float
        Log-normal width of the turbulent fraction modulation.
    turb_slope : float
        C_l ~ l^turb_slope of both turbulent fields.
    turb_lmin : int
        Smallest multipole of the turbulent fields.
    """

    thin_frac: float = 0.005
    thick_frac: float = 0.02
    halo_frac: float = 0.20
    loop_frac: float = 0.45
    bulge_frac: float = 0.02
    regions_frac: float = 0.0
    field_l_deg: float = 80.0
    angle_rms_deg: float = 15.0
    frac_eps: float = 0.3
    turb_slope: float = -2.0
    turb_lmin: int = 2

    def __post_init__(self) -> None:
        for key in ("thin_frac", "thick_frac", "halo_frac", "loop_frac", "bulge_frac", "regions_frac"):
            v = getattr(self, key)
            if not (np.isfinite(v) and 0.0 <= v <= 0.75):
                raise ValueError(f"GalaxyPolParams.{key} must be in [0, 0.75], not {v!r}")
        for key in ("angle_rms_deg", "frac_eps"):
            if not (np.isfinite(getattr(self, key)) and getattr(self, key) >= 0.0):
                raise ValueError(f"GalaxyPolParams.{key} must be finite and >= 0, not {getattr(self, key)!r}")
        if self.turb_lmin < 1:
            raise ValueError(f"GalaxyPolParams.turb_lmin must be >= 1, not {self.turb_lmin}")


def _local_basis(vec: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """e_theta (south) and e_phi (east) at unit vectors ``vec`` (3, n)."""
    theta = np.arccos(np.clip(vec[2], -1.0, 1.0))
    phi = np.arctan2(vec[1], vec[0])
    e_theta = np.array([np.cos(theta) * np.cos(phi), np.cos(theta) * np.sin(phi), -np.sin(theta)])
    e_phi = np.array([-np.sin(phi), np.cos(phi), np.zeros_like(phi)])
    return e_theta, e_phi


def _spin2_phase(tangent: NDArray[np.float64], e_theta: NDArray[np.float64],
                 e_phi: NDArray[np.float64]) -> NDArray[np.complex128]:
    """exp(2 i gamma) of tangent vectors, gamma from e_theta toward e_phi (COSMO)."""
    gamma = np.arctan2(np.sum(tangent * e_phi, axis=0), np.sum(tangent * e_theta, axis=0))
    return np.exp(2j * gamma)


def _turbulence(nside_model: int, lmax: int, seed: int, pp: GalaxyPolParams) -> tuple[NDArray, NDArray]:
    """The turbulent angle field (rad) and fraction modulation at the pixel centres."""
    rng = np.random.default_rng((int(seed), 1))
    ell = np.arange(lmax + 1, dtype=np.float64)
    cl = np.zeros(lmax + 1)
    sel = ell >= pp.turb_lmin
    cl[sel] = ell[sel] ** pp.turb_slope
    band = min(lmax, CALIBRATION_LMAX)  # unit rms over the calibrated band: a finer sky continues it
    in_band = slice(None) if band == lmax else hp.Alm.getlm(lmax)[0] <= band
    fields = []
    for _ in range(2):
        alm = gaussian_alm(cl, rng)
        rms = alm_rms(alm[in_band], band)
        fields.append(hp.alm2map(alm / rms if rms > 0 else alm, nside_model, lmax=lmax, pixwin=False))
    dgamma = np.radians(pp.angle_rms_deg) * fields[0]
    mod = np.exp(pp.frac_eps * fields[1] - 0.5 * pp.frac_eps**2)
    return dgamma, mod


def galaxy30_pol_maps(comp: dict[str, NDArray[np.float64]], p: Galaxy30Params, pp: GalaxyPolParams,
                      seed: int, lmax: int) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Unsmoothed Q, U (K, COSMO) at the pixel centres of the components' grid.

    Parameters
    ----------
    comp : dict
        :func:`~gsc_harmonic.sky.galaxy.galaxy_components` (unit amplitudes), RING.
    p : Galaxy30Params
        The intensity model (amplitudes A_c, loop geometry).
    pp : GalaxyPolParams
        The polarization model.
    seed : int
        Seed of the turbulence (stream ``default_rng((seed, 1))``).
    lmax : int
        Band limit of the turbulent fields.

    Returns
    -------
    (Q, U) : numpy.ndarray
        K_RJ, RING at the components' nside.
    """
    npix = comp["thin"].size
    nside_model = hp.npix2nside(npix)
    vec = np.asarray(hp.pix2vec(nside_model, np.arange(npix)))
    e_theta, e_phi = _local_basis(vec)
    b_field = _unit(np.radians(pp.field_l_deg), 0.0)
    along = b_field @ vec
    b_perp = b_field[:, None] - along[None, :] * vec
    g = 1.0 - along**2
    phase_disk = -_spin2_phase(b_perp, e_theta, e_phi)  # E-vector perpendicular to B_perp
    c_loop = _unit(np.radians(p.loop_l_deg), np.radians(p.loop_b_deg))
    radial = c_loop[:, None] - (c_loop @ vec)[None, :] * vec
    phase_loop = _spin2_phase(radial, e_theta, e_phi)  # E-vector toward the loop's centre
    p_field = (pp.thin_frac * p.thin_K * comp["thin"] + pp.thick_frac * p.thick_K * comp["thick"]
               + pp.halo_frac * p.halo_K * comp["halo"] + pp.bulge_frac * p.bulge_K * comp["bulge"]
               + pp.regions_frac * p.regions_scale * comp["regions"]) * g
    dgamma, mod = _turbulence(nside_model, lmax, seed, pp)
    pol = (p_field * phase_disk + pp.loop_frac * p.loop_K * comp["loop"] * phase_loop) * mod * np.exp(2j * dgamma)
    return pol.real.copy(), pol.imag.copy()


def galaxy30_pol(
    nside: int = 128,
    seed: int = 1234,
    *,
    fwhm_deg: float = 1.2,
    lmax: int | None = None,
    params: Galaxy30Params | None = None,
    pol_params: GalaxyPolParams | None = None,
    name: str = "galaxy30_pol",
) -> Sky:
    """Synthetic polarized 30 GHz Galaxy: T, E, B a_lm (K_RJ, galactic, COSMO).

    Parameters
    ----------
    nside, seed, fwhm_deg, lmax, params
        As :func:`gsc_harmonic.sky.galaxy.galaxy30`; T is that function's a_lm
        bit for bit.
    pol_params : GalaxyPolParams, optional
        Polarization model; default the calibrated :class:`GalaxyPolParams`.
    name : str
        Sky label.

    Returns
    -------
    Sky
        Polarized, a_lm-defined (3, nalm) at ``lmax`` (default ``3 nside - 1``).
    """
    t_alm, comp, p = galaxy30_parts(nside, seed, fwhm_deg=fwhm_deg, lmax=lmax, params=params)
    pp = GalaxyPolParams() if pol_params is None else pol_params
    lmax = hp.Alm.getlmax(t_alm.size)
    q, u = galaxy30_pol_maps(comp, p, pp, int(seed), lmax)
    teb = np.asarray(hp.map2alm([np.zeros_like(q), q, u], lmax=lmax, iter=3, pol=True, use_pixel_weights=False))
    if fwhm_deg > 0.0:
        bl = hp.gauss_beam(np.radians(fwhm_deg), lmax=lmax, pol=True)
        teb[1] = hp.almxfl(teb[1], bl[:, 1])
        teb[2] = hp.almxfl(teb[2], bl[:, 2])
    teb[0] = t_alm
    log.debug("galaxy30_pol: nside %d, seed %d, lmax %d, fwhm %.2f deg", nside, seed, lmax, fwhm_deg)
    return Sky(alm=teb, name=name)


def polarization_statistics(sky: Sky, nside: int = 128) -> dict[str, float]:
    """Polarization statistics of a polarized sky, compare :data:`POL_TARGETS`.

    Parameters
    ----------
    sky : Sky
        Polarized, galactic.
    nside : int
        nside at which T, Q, U are synthesised.

    Returns
    -------
    dict
        ``frac_median_plane`` (median p = P/T at |b| < 5 deg), ``frac_median_high``
        and ``frac_p90_high`` (median and 90th percentile of p at |b| > 30 deg),
        ``P_median_high_K``, ``P_median_plane_K``, ``P_max_K`` (K), ``frac_spur``
        (median p within 3 deg of Loop I's ridge at b > 30 deg) and
        ``perpendicular_plane`` (fraction of |b| < 3 deg pixels, among those with P
        above its median there, whose E-vector is within 30 deg of the meridian,
        i.e. perpendicular to the plane).
    """
    t, q, u = sky.maps_tqu(nside)
    pol = np.hypot(q, u)
    frac = pol / t
    vec = np.asarray(hp.pix2vec(nside, np.arange(t.size)))
    b = np.degrees(np.arcsin(np.clip(vec[2], -1.0, 1.0)))
    plane, high, thin = np.abs(b) < 5.0, np.abs(b) > 30.0, np.abs(b) < 3.0
    p = Galaxy30Params()
    c_loop = _unit(np.radians(p.loop_l_deg), np.radians(p.loop_b_deg))
    d_loop = np.degrees(np.arccos(np.clip(c_loop @ vec, -1.0, 1.0)))
    spur = (np.abs(d_loop - p.loop_radius_deg) < 3.0) & (b > 30.0)
    gamma = 0.5 * np.arctan2(u, q)
    bright = thin & (pol > np.median(pol[thin]))
    return {
        "frac_median_plane": float(np.median(frac[plane])),
        "frac_median_high": float(np.median(frac[high])),
        "frac_p90_high": float(np.percentile(frac[high], 90.0)),
        "P_median_high_K": float(np.median(pol[high])),
        "P_median_plane_K": float(np.median(pol[plane])),
        "P_max_K": float(pol.max()),
        "frac_spur": float(np.median(frac[spur])),
        "perpendicular_plane": float(np.mean(np.abs(gamma[bright]) < np.radians(30.0))),
    }
