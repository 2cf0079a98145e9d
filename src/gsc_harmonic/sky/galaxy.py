"""Synthetic 30 GHz Galaxy (antenna temperature, K_RJ, galactic frame).

Stands in for the 30 GHz Galaxy map of Burigana et al. (2001), Sect. 2.3 (a
"small angular extrapolation" of COBE-DMR-era templates at ~1.2 deg), which is
not public.  It is a parametric model of synchrotron + free-free emission,
deterministic from a seed, smoothed to 1.2 deg FWHM in harmonic space and
calibrated so that its statistics match the paper's:

==========================  ================  ==============================
statistic                   paper, Sect. 2.3  this model, seed 1234, nside 128
==========================  ================  ==============================
area with T_a > 2 mK        ~13 deg^2         13.6 deg^2
area with T_a > 1.5 mK      ~73 deg^2         77.4 deg^2
area with T_a > 1 mK        ~230 deg^2        231.6 deg^2
minimum                     ~0.05 mK          0.047 mK
median ("50 % of the sky")  ~0.1 mK           0.103 mK
maximum                     --                2.55 mK at (l, b) = (359.6, 0)
==========================  ================  ==============================

(:func:`galaxy_statistics` computes them; ``tests/test_sky.py`` holds them to
+-20 %.)

Model (angles l, b galactic; ``d(n, n_0)`` the angular distance)::

    T_raw(n) = [ T_thin(n) + T_thick(n) ] M_disk(n) + [ T_halo(n) + T_loop(n) ] M_halo(n)
               + T_bulge(n) + sum_k T_k exp(-d(n, n_k)^2 / 2 sigma_k^2)

* thin disk (free-free + synchrotron): ``A_thin P(l; l_thin, f_thin) exp(-|b|/h_thin)``
  with the longitude profile ``P(l; s, f) = f + (1 - f) exp(-|l|/s)``, l in (-180, 180];
* thick synchrotron disk: ``A_thick P(l; l_thick, f_thick) exp(-|b|/h_thick)``;
* halo, a softened cosecant law: ``A_halo (1 + a cos l) / sqrt(sin^2 b + sin^2 b_c)``
  (so ``A_halo (1 + a cos l)`` at the poles);
* Loop I / North Polar Spur: a Gaussian ring (radius 58 deg, centre l = 329 deg, b = 17.5 deg);
* Galactic-centre bulge: elliptical Gaussian at (0, 0);
* bright regions (Cygnus X, Carina, W43, W49/W51, Vela, Cas A, Orion, ...): circular Gaussians;
* modulation ``M = exp(eps g - eps^2 / 2)`` (log-normal, positive, unit mean for a
  Gaussian g) with ``g`` a unit-rms Gaussian random field with
  ``C_l ~ l^-3`` for ``l >= 8`` (small scales only, so that the disk is not
  brightened or dimmed as a whole by a random quadrupole) and unit rms over
  ``l <= 383`` (:func:`galaxy_random_alm`), drawn from
  ``numpy.random.default_rng(seed)``: the random small-scale structure,
  proportional to the disk (``eps_disk = 0.25``) and halo (``eps_halo = 0.07``).
  The disk modulation is tapered to zero at the Galactic centre,
  ``eps(n) = eps_disk (1 - exp(-d(n, GC)^2 / 2 (10 deg)^2))``, so the brightest
  region, which alone sets the area above 2 mK, does not depend on the seed.

``T_raw`` is evaluated at pixel centres at ``nside_model = 2 nside``, expanded
with ``healpy.map2alm`` (3 iterations) up to ``lmax`` (default ``3 nside - 1``),
multiplied by the Gaussian beam ``healpy.gauss_beam(fwhm)`` and returned as an
a_lm-defined :class:`~gsc_harmonic.sky.base.Sky`: both engines see the same
band-limited function.  At the default FWHM = 1.2 deg and nside = 128 the beam
is 3e-3 at lmax = 383, so the truncation is negligible.

Calibration: the amplitudes ``thin_K, thick_K, halo_K, bulge_K, regions_scale``
of :class:`Galaxy30Params` were fitted once, offline, at nside 128 (statistics
on the nside-128 synthesis), by Nelder-Mead on the sum of squared log-ratios
to the five targets over seeds 1234 (weight 3) and 1..7 (weight 1); the shape
parameters were set by hand.  Seed 1234 lands within 6 % of every target; over
seeds 1..12 the areas above 2 / 1.5 / 1 mK scatter by about 16 / 16 / 6 % (rms)
and stay within about +-35 %, min and median within a few %.  Other nside give
a slightly different map (the model grid and the band limit change).

Low nside
---------
The band limit ``3 nside - 1`` cuts the 0.6-degree thin disk and the compact
regions sharply, and the cut rings: below nside 32 the band-limited map can dip
below 0 K, which no antenna temperature does.  Minimum of the map (synthesised
at ``min(16 nside, 256)``) over seeds 0..40 and 1234:

=====  ===================  ======================  ===============
nside  seeds below 0 K      lowest minimum (K)      seed 1234 (K)
=====  ===================  ======================  ===============
1, 2   all                  -2.4e-4, -7.7e-5        same
4      all                  -1.2e-4                 -7.7e-5
8      all                  -4.7e-5                 -3.3e-5
16     16 of 42             -6.4e-6                 +5.8e-6
32     none                 +2.5e-5                 +3.7e-5
=====  ===================  ======================  ===============

(at nside 1, 2 the band limit is below ``random_lmin = 8``: the random field is
empty and set to 0, so the sky does not depend on the seed).  The configuration
refuses ``sky.nside < 16`` for ``galaxy30`` and ``galaxy30_pol``
(:data:`gsc_harmonic.config.choices.SKY_MIN_NSIDE`); :func:`galaxy30_parts`,
at its default band limit, refuses a sky whose map dips below 0 K, naming the
nside, the seed and the place (nside >= 32 is positive for every seed tested).  Smoothing more at low
nside would keep the map positive but change the sky the configuration names;
it is not done.

Resolution
----------
``sky.fwhm_arcmin`` (10 to 72 arcmin, default 72 = 1.2 deg) with ``sky.nside`` up to 1024 gives
a finer Galaxy; the default sky is unchanged bit for bit.  A FWHM below 72' needs an nside whose
band limit resolves it as the default does, ``(3 nside - 1) 3 nside FWHM^2 >= 383 x 384 x 72^2``
(:func:`gsc_harmonic.config.sections.galaxy_min_nside`: 36' at 256, 18' at 512, 10' at 1024,
where ``b_l`` = 7.4e-4 at l = 3071).  Nothing is fitted at the new scales; the model is evaluated
on the finer grid and its small-scale law continues:

* the random field g keeps ``C_l = A l^-3``, A fixed by unit rms over ``8 <= l <= 383``, at every
  band limit: its a_lm up to l = 383 are the default sky's bit for bit (ell-major draws), and the
  same law goes on to ``3 nside - 1`` (``tests/test_galaxy_resolution.py``).  g was once scaled
  to unit rms over its whole band, which lowered its l <= 383 part by 0.46 / 0.69 / 0.80 % at
  nside 256 / 512 / 1024: skies at nside >= 256 differ from that by up to 1.4e-4 of the largest
  a_lm (nside 256);
* the sky's spectrum is ``C_l = b_l^2 C_l^raw`` with ``b_l = exp(-l (l + 1) sigma^2 / 2)``,
  ``sigma = FWHM / sqrt(8 ln 2)``.  The default sky's ``C_l^raw`` at ``100 <= l <= 383`` is
  ``3.1e-15 K^2 (l / 400)^-4.21`` (seed 1234), and the finer skies continue it: slope -4.21 at
  400 <= l <= 674 (nside 256), -4.20 at 400-800 (nside 1024), amplitude 0.85-0.97 of the
  continued law up to l = 1000.  Above l ~ 1000 the random structure (the modulated disk, C_l ~
  l^-3) takes over from the smooth shapes (~ l^-4.8): the local slope is -3.64 at 800-1500 and
  -3.26 at 1500-2427 (= 3 sigma_l of 10'), 2.0x the continued -4.21 law at l = 2427.  At
  l < 100 the nside-1024 sky equals the default within 0.2 % (a_lm rms, both at 72').

The minimum stays that of the default sky (0.046 mK at nside 1024, 10'; the map passes the
positivity check, made at the sky's own nside above 256).  Cost at nside 1024 (model grid 2048,
evaluated in blocks of 4 Mi pixels): peak 1.9 GiB, 87 CPU-seconds (healpy's transforms threaded).
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field

import healpy as hp
import numpy as np
from numpy.typing import NDArray

from .base import Sky
from .random import alm_rms, gaussian_alm

log = logging.getLogger(__name__)

__all__ = [
    "Galaxy30Params",
    "BrightRegion",
    "CALIBRATION_LMAX",
    "MODEL_BLOCK_PIXELS",
    "DEFAULT_REGIONS",
    "PAPER_STATISTICS",
    "galaxy30",
    "galaxy30_parts",
    "galaxy_components",
    "galaxy_random_alm",
    "galaxy_statistics",
]

#: The 30 GHz Galaxy statistics of Burigana et al. (2001), Sect. 2.3 (K and deg^2).
PAPER_STATISTICS: dict[str, float] = {
    "area_above_2mK_deg2": 13.0,
    "area_above_1.5mK_deg2": 73.0,
    "area_above_1mK_deg2": 230.0,
    "min_K": 0.05e-3,
    "median_K": 0.1e-3,
}

#: Band limit of the calibration (nside 128): the random field has unit rms over l <= this
#: at every nside, so a finer sky continues the calibrated one (module docstring, "Resolution").
CALIBRATION_LMAX = 3 * 128 - 1
#: Pixels of the model grid evaluated at once (the whole grid up to nside_model 512).
MODEL_BLOCK_PIXELS = 1 << 22


@dataclass(frozen=True)
class BrightRegion:
    """A bright Galactic region modelled as a circular Gaussian.

    Attributes
    ----------
    name : str
        Label.
    l_deg, b_deg : float
        Galactic longitude and latitude of the centre (deg).
    sigma_deg : float
        Gaussian width (deg), before the final smoothing.
    peak_K : float
        Peak antenna temperature before smoothing (K), scaled by
        :attr:`Galaxy30Params.regions_scale`.
    """

    name: str
    l_deg: float
    b_deg: float
    sigma_deg: float
    peak_K: float


#: Bright star-forming regions and supernova remnants (positions from the
#: literature, sizes and 30 GHz peaks schematic).
DEFAULT_REGIONS: tuple[BrightRegion, ...] = (
    BrightRegion("Cygnus X", 80.0, 0.8, 1.6, 1.6e-3),
    BrightRegion("Carina", 287.6, -0.6, 1.1, 1.6e-3),
    BrightRegion("NGC 3603", 291.6, -0.5, 0.6, 0.8e-3),
    BrightRegion("W43", 30.8, 0.0, 0.8, 1.4e-3),
    BrightRegion("W49", 43.2, 0.0, 0.6, 0.9e-3),
    BrightRegion("W51", 49.4, -0.4, 0.7, 1.0e-3),
    BrightRegion("M17", 15.0, -0.7, 0.6, 1.0e-3),
    BrightRegion("M8/M20", 6.0, -1.2, 0.8, 0.8e-3),
    BrightRegion("RCW 49/G305", 305.3, 0.1, 0.9, 1.0e-3),
    BrightRegion("G333", 333.0, -0.4, 0.9, 0.9e-3),
    BrightRegion("Vela", 263.9, -3.3, 2.0, 0.4e-3),
    BrightRegion("Cas A", 111.7, -2.1, 0.3, 1.2e-3),
    BrightRegion("W3/W4/W5", 134.0, 1.0, 1.2, 0.35e-3),
    BrightRegion("Orion A", 209.0, -19.4, 1.0, 0.35e-3),
    BrightRegion("Orion B", 206.5, -16.4, 0.8, 0.2e-3),
    BrightRegion("Crab", 184.6, -5.8, 0.3, 0.8e-3),
    BrightRegion("rho Oph", 353.0, 17.0, 2.5, 0.08e-3),
    BrightRegion("Gum nebula", 258.0, -2.0, 8.0, 0.06e-3),
)


@dataclass(frozen=True)
class Galaxy30Params:
    """Parameters of the synthetic 30 GHz Galaxy (K, deg).

    The defaults are the calibrated values (see the module docstring); change
    them only knowingly, since the statistics tests assume them.
    """

    thin_K: float = 1.91e-3
    thin_h_deg: float = 0.6
    thin_l_deg: float = 50.0
    thin_floor: float = 0.08
    thick_K: float = 0.791e-3
    thick_h_deg: float = 5.0
    thick_l_deg: float = 60.0
    thick_floor: float = 0.2
    halo_K: float = 0.0715e-3
    halo_core_deg: float = 30.0
    halo_cos_l: float = 0.15
    loop_K: float = 0.03e-3
    loop_l_deg: float = 329.0
    loop_b_deg: float = 17.5
    loop_radius_deg: float = 58.0
    loop_width_deg: float = 3.0
    bulge_K: float = 0.657e-3
    bulge_sigma_l_deg: float = 3.0
    bulge_sigma_b_deg: float = 1.2
    regions: tuple[BrightRegion, ...] = field(default=DEFAULT_REGIONS)
    regions_scale: float = 0.866
    eps_disk: float = 0.25
    eps_halo: float = 0.07
    gc_quiet_deg: float = 10.0
    random_lmin: int = 8
    random_slope: float = -3.0

    def __post_init__(self) -> None:
        for key in ("thin_h_deg", "thin_l_deg", "thick_h_deg", "thick_l_deg", "halo_core_deg",
                    "loop_radius_deg", "loop_width_deg", "bulge_sigma_l_deg", "bulge_sigma_b_deg", "gc_quiet_deg"):
            if not getattr(self, key) > 0.0:
                raise ValueError(f"Galaxy30Params.{key} must be > 0, not {getattr(self, key)!r}")
        for key in ("thin_K", "thick_K", "halo_K", "loop_K", "bulge_K", "regions_scale", "eps_disk", "eps_halo"):
            if not (np.isfinite(getattr(self, key)) and getattr(self, key) >= 0.0):
                raise ValueError(f"Galaxy30Params.{key} must be finite and >= 0, not {getattr(self, key)!r}")
        if self.random_lmin < 1:
            raise ValueError(f"Galaxy30Params.random_lmin must be >= 1, not {self.random_lmin}")


def _lon_profile(l_wrapped: NDArray[np.float64], scale: float, floor: float) -> NDArray[np.float64]:
    return floor + (1.0 - floor) * np.exp(-np.abs(l_wrapped) / scale)


def _unit(l_rad: float, b_rad: float) -> NDArray[np.float64]:
    return np.array([np.cos(b_rad) * np.cos(l_rad), np.cos(b_rad) * np.sin(l_rad), np.sin(b_rad)])


def galaxy_random_alm(lmax: int, seed: int, params: Galaxy30Params) -> NDArray[np.complex128]:
    """a_lm of the random modulation field g (dimensionless, healpy layout at ``lmax``).

    ``C_l = A l^random_slope`` for ``random_lmin <= l <= lmax``, drawn ell-major from
    ``numpy.random.default_rng(seed)`` (:func:`~gsc_harmonic.sky.random.gaussian_alm`: the
    a_lm up to any l do not depend on ``lmax``), scaled so that the part at
    ``l <= min(lmax, CALIBRATION_LMAX)`` has unit rms over the sphere: a higher ``lmax``
    keeps the calibrated band's a_lm bit for bit and continues the same law above it.
    """
    p = params
    rng = np.random.default_rng(seed)
    ell = np.arange(lmax + 1, dtype=np.float64)
    cl = np.zeros(lmax + 1)
    sel = ell >= p.random_lmin
    cl[sel] = ell[sel] ** p.random_slope
    galm = gaussian_alm(cl, rng)
    band = min(lmax, CALIBRATION_LMAX)
    rms = alm_rms(galm if band == lmax else galm[hp.Alm.getlm(lmax)[0] <= band], band)
    if rms > 0.0:  # else no multipole in [random_lmin, band] (lmax < 8): no random structure, g = 0
        galm /= rms
    return galm


def _shapes(pix: NDArray[np.int64], nside_model: int, g: NDArray[np.float64],
            p: Galaxy30Params) -> dict[str, NDArray[np.float64]]:
    """thin, thick, halo, loop (modulated) and bulge at the RING pixels ``pix`` (g: the field there)."""
    vec = np.asarray(hp.pix2vec(nside_model, pix))
    theta, phi = hp.pix2ang(nside_model, pix)
    b = 0.5 * np.pi - theta
    absb_deg = np.degrees(np.abs(b))
    l_wr = np.degrees(np.angle(np.exp(1j * phi)))  # (-180, 180]
    d_gc = np.degrees(np.arccos(np.clip(vec[0], -1.0, 1.0)))  # distance from (l, b) = (0, 0)
    eps_disk = p.eps_disk * (1.0 - np.exp(-0.5 * (d_gc / p.gc_quiet_deg) ** 2))
    m_disk = np.exp(eps_disk * g - 0.5 * eps_disk**2)
    m_halo = np.exp(p.eps_halo * g - 0.5 * p.eps_halo**2)

    thin = _lon_profile(l_wr, p.thin_l_deg, p.thin_floor) * np.exp(-absb_deg / p.thin_h_deg) * m_disk
    thick = _lon_profile(l_wr, p.thick_l_deg, p.thick_floor) * np.exp(-absb_deg / p.thick_h_deg) * m_disk
    halo = (1.0 + p.halo_cos_l * np.cos(phi)) / np.sqrt(np.sin(b) ** 2 + np.sin(np.radians(p.halo_core_deg)) ** 2)
    halo *= m_halo
    c_loop = _unit(np.radians(p.loop_l_deg), np.radians(p.loop_b_deg))
    d_loop = np.degrees(np.arccos(np.clip(c_loop @ vec, -1.0, 1.0)))
    loop = np.exp(-0.5 * ((d_loop - p.loop_radius_deg) / p.loop_width_deg) ** 2) * m_halo
    bulge = np.exp(-0.5 * (l_wr / p.bulge_sigma_l_deg) ** 2 - 0.5 * (np.degrees(b) / p.bulge_sigma_b_deg) ** 2)
    return {"thin": thin, "thick": thick, "halo": halo, "loop": loop, "bulge": bulge}


def _regions(nside_model: int, p: Galaxy30Params) -> NDArray[np.float64]:
    """The bright regions' Gaussians (K for regions_scale = 1), RING at ``nside_model``."""
    regions = np.zeros(hp.nside2npix(nside_model))
    for reg in p.regions:
        c = _unit(np.radians(reg.l_deg), np.radians(reg.b_deg))
        pix = hp.query_disc(nside_model, c, np.radians(6.0 * reg.sigma_deg))
        vec = np.asfortranarray(hp.pix2vec(nside_model, pix))  # the layout (and BLAS path) of vec[:, pix]
        d = np.arccos(np.clip(c @ vec, -1.0, 1.0))
        regions[pix] += reg.peak_K * np.exp(-0.5 * (d / np.radians(reg.sigma_deg)) ** 2)
    return regions


def galaxy_components(
    nside_model: int, lmax: int, seed: int, params: Galaxy30Params
) -> dict[str, NDArray[np.float64]]:
    """Unit-amplitude model components at the pixel centres (RING, ``nside_model``).

    Returns a dict with ``"thin"``, ``"thick"``, ``"halo"``, ``"loop"`` (each
    already multiplied by its log-normal modulation), ``"bulge"`` and
    ``"regions"`` (in K for ``regions_scale = 1``), so that
    ``T_raw = thin_K*thin + thick_K*thick + halo_K*halo + loop_K*loop
    + bulge_K*bulge + regions_scale*regions``.  Used by the polarized Galaxy and by
    the offline calibration (:func:`galaxy30` evaluates the same in blocks of pixels).

    Parameters
    ----------
    nside_model : int
        nside of the evaluation grid.
    lmax : int
        Band limit of the random modulation field (:func:`galaxy_random_alm`).
    seed : int
        Seed of ``numpy.random.default_rng`` for the random field.
    params : Galaxy30Params
        Shapes (the amplitudes are not applied here).
    """
    g = hp.alm2map(galaxy_random_alm(lmax, seed, params), nside_model, lmax=lmax, pixwin=False)
    comp = _shapes(np.arange(hp.nside2npix(nside_model)), nside_model, g, params)
    comp["regions"] = _regions(nside_model, params)
    return comp


def _raw_map(nside_model: int, lmax: int, seed: int, p: Galaxy30Params,
             block: int = MODEL_BLOCK_PIXELS) -> NDArray[np.float64]:
    """T_raw (K, RING at ``nside_model``) evaluated ``block`` pixels at a time.

    The same numbers as ``_combine(galaxy_components(...))`` (element by element), holding
    the field g, the regions and T_raw whole but the other components one block at a time
    (at nside 1024 the whole components would take ~5 GiB).
    """
    g = hp.alm2map(galaxy_random_alm(lmax, seed, p), nside_model, lmax=lmax, pixwin=False)
    regions = _regions(nside_model, p)
    raw = np.empty(regions.size)
    for lo in range(0, raw.size, block):
        sl = slice(lo, min(lo + block, raw.size))
        comp = _shapes(np.arange(sl.start, sl.stop), nside_model, g[sl], p)
        comp["regions"] = regions[sl]
        raw[sl] = _combine(comp, p)
    return raw


def _combine(comp: dict[str, NDArray[np.float64]], p: Galaxy30Params) -> NDArray[np.float64]:
    return (p.thin_K * comp["thin"] + p.thick_K * comp["thick"] + p.halo_K * comp["halo"]
            + p.loop_K * comp["loop"] + p.bulge_K * comp["bulge"] + p.regions_scale * comp["regions"])


def galaxy30(
    nside: int = 128,
    seed: int = 1234,
    *,
    fwhm_deg: float = 1.2,
    lmax: int | None = None,
    params: Galaxy30Params | None = None,
    name: str = "galaxy30",
) -> Sky:
    """Synthetic 30 GHz Galaxy, a_lm-defined, galactic frame, K_RJ.

    Parameters
    ----------
    nside : int
        Resolution parameter: the model is evaluated at ``2 nside`` and band-limited
        at ``3 nside - 1`` (default 128; the calibration was done at 128).
    seed : int
        Seed of the random small-scale field (``numpy.random.default_rng(seed)``);
        the same seed always gives the same sky.
    fwhm_deg : float
        FWHM (deg) of the final Gaussian smoothing (default 1.2, the paper's resolution;
        the configuration's ``sky.fwhm_arcmin / 60``, module docstring "Resolution").
    lmax : int, optional
        Band limit of the returned a_lm; default ``3 nside - 1``.  At the
        default, a sky whose map dips below 0 K is refused (ValueError, see
        "Low nside" in the module docstring); an explicit ``lmax`` is taken as
        asked, ringing included (benchmarks use ``fwhm_deg=0`` skies).
    params : Galaxy30Params, optional
        Model parameters; default the calibrated :class:`Galaxy30Params`.
    name : str
        Sky label.

    Returns
    -------
    Sky
        a_lm-defined at ``lmax``.

    Raises
    ------
    ValueError
        Invalid arguments, or (default ``lmax``) a band-limited map that dips
        below 0 K (every seed below nside 16, some at 16; module docstring).
    """
    alm, _, _ = galaxy30_parts(nside, seed, fwhm_deg=fwhm_deg, lmax=lmax, params=params, components=False)
    return Sky(alm=alm, name=name)


def galaxy30_parts(
    nside: int = 128,
    seed: int = 1234,
    *,
    fwhm_deg: float = 1.2,
    lmax: int | None = None,
    params: Galaxy30Params | None = None,
    components: bool = True,
) -> tuple[NDArray[np.complex128], dict[str, NDArray[np.float64]], Galaxy30Params]:
    """The T a_lm of :func:`galaxy30` (K, smoothed) and the model behind them.

    Same arguments as :func:`galaxy30`, and ``components``: False evaluates the model in
    blocks of pixels and returns no components (what :func:`galaxy30` does: ~0.2 of the
    memory at nside 1024; the same a_lm).  Used by :func:`galaxy30` and by the polarized
    Galaxy (:mod:`gsc_harmonic.sky.galaxy_pol`), whose T is therefore the same bits.

    Returns
    -------
    alm : numpy.ndarray
        complex128 T a_lm, healpy layout at ``lmax``, K, smoothed to ``fwhm_deg``.
    components : dict
        :func:`galaxy_components` at ``nside_model = 2 nside`` (unit amplitudes); empty
        for ``components=False``.
    params : Galaxy30Params
        The parameters used.
    """
    if not hp.isnsideok(nside):
        raise ValueError(f"nside must be a positive integer valid for HEALPix RING, not {nside!r}")
    if not (np.isfinite(fwhm_deg) and fwhm_deg >= 0.0):
        raise ValueError(f"fwhm_deg must be finite and >= 0, not {fwhm_deg!r}")
    p = Galaxy30Params() if params is None else params
    default_band = lmax is None  # the configuration's sky: checked to be positive below
    lmax = 3 * nside - 1 if lmax is None else int(lmax)
    if lmax < 0:
        raise ValueError(f"lmax must be >= 0, not {lmax}")
    nside_model = 2 * nside
    if components:
        comp = galaxy_components(nside_model, lmax, int(seed), p)
        raw = _combine(comp, p)
    else:
        comp, raw = {}, _raw_map(nside_model, lmax, int(seed), p)
    alm = hp.map2alm(raw, lmax=lmax, iter=3, use_pixel_weights=False)
    del raw
    if fwhm_deg > 0.0:
        alm = hp.almxfl(alm, hp.gauss_beam(np.radians(fwhm_deg), lmax=lmax))
    if default_band:
        _check_positive(alm, lmax, nside, int(seed), fwhm_deg)
    log.debug("galaxy30: nside %d, seed %d, lmax %d, fwhm %.2f deg", nside, seed, lmax, fwhm_deg)
    return alm, comp, p


def _check_positive(alm: NDArray[np.complex128], lmax: int, nside: int, seed: int, fwhm_deg: float) -> None:
    """Refuse a band-limited Galaxy that dips below 0 K (the cut at ``lmax`` rings; see the module docstring).

    The map is synthesised at ``max(min(16 nside, 256), nside)``: about 5 pixels per wavelength of
    l = lmax up to nside 16, below which the dips are found, and the sky's own pixels above 256.
    """
    check_nside = max(min(16 * nside, 256), nside)
    m = hp.alm2map(alm, check_nside, lmax=lmax, pixwin=False)
    i = int(np.argmin(m))
    if m[i] < 0.0:
        theta, phi = hp.pix2ang(check_nside, i)
        raise ValueError(
            f"galaxy30: nside {nside}, seed {seed}: the band-limited Galaxy (lmax {lmax}, FWHM {fwhm_deg:g} deg) "
            f"dips to {m[i]:.3g} K at (l, b) = ({np.degrees(phi):.1f}, {90.0 - np.degrees(theta):.1f}) deg: the cut "
            f"at lmax rings below 0 K; use {'another seed or ' if nside >= 16 else ''}nside >= 32 (positive for "
            "every seed tested)")


def galaxy_statistics(sky_map: NDArray[np.float64] | Sky, nside: int | None = None) -> dict[str, float]:
    """The Sect. 2.3 statistics of a temperature map (compare :data:`PAPER_STATISTICS`).

    Parameters
    ----------
    sky_map : numpy.ndarray or Sky
        HEALPix map in K (any ordering: only pixel counts are used), or a Sky.
    nside : int, optional
        For a Sky: the nside at which to synthesise it; default its native nside,
        or ``(lmax_native + 1) // 3`` for an a_lm-defined Sky.

    Returns
    -------
    dict
        ``area_above_2mK_deg2``, ``area_above_1.5mK_deg2``, ``area_above_1mK_deg2``
        (pixel count times pixel area, deg^2), ``min_K``, ``median_K``, ``max_K``,
        ``mean_K`` and ``nside``.
    """
    if isinstance(sky_map, Sky):
        if nside is None:
            nside = sky_map.nside_native or max(1, (sky_map.lmax_native + 1) // 3)
            nside = 1 << int(np.floor(np.log2(nside)))
        m = sky_map.map(nside)
    else:
        m = np.asarray(sky_map, dtype=np.float64)
    if m.ndim != 1 or not hp.isnpixok(m.size):
        raise ValueError(f"galaxy_statistics: {m.size} pixels is not 12*nside**2")
    pix_deg2 = 4.0 * np.pi * np.degrees(1.0) ** 2 / m.size
    return {
        "area_above_2mK_deg2": float(np.count_nonzero(m > 2.0e-3) * pix_deg2),
        "area_above_1.5mK_deg2": float(np.count_nonzero(m > 1.5e-3) * pix_deg2),
        "area_above_1mK_deg2": float(np.count_nonzero(m > 1.0e-3) * pix_deg2),
        "min_K": float(m.min()),
        "median_K": float(np.median(m)),
        "max_K": float(m.max()),
        "mean_K": float(m.mean()),
        "nside": int(hp.npix2nside(m.size)),
    }
