"""A finer synthetic Galaxy (``sky.fwhm_arcmin``): the default unchanged, the small-scale law continued.

The stated spectrum (``gsc_harmonic.sky.galaxy``, "Resolution"): the random modulation field keeps
C_l = A l^-3 with unit rms over the calibrated band l <= 383 at every band limit, and the sky's
unsmoothed spectrum continues the power law of the default sky (fitted at 100 <= l <= 383), times
the Gaussian window of the chosen FWHM.  Tests stay at nside <= 256 (a few seconds).
"""
from __future__ import annotations

import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.config import ConfigError, RunConfig, SkyConfig, apply_overrides
from gsc_harmonic.config.sections import galaxy_min_nside
from gsc_harmonic.pipeline.paper_run import build_sky
from gsc_harmonic.sky.galaxy import (
    CALIBRATION_LMAX,
    Galaxy30Params,
    _combine,
    _raw_map,
    galaxy30,
    galaxy_components,
    galaxy_random_alm,
)

FINE_NSIDE, FINE_FWHM_ARCMIN = 256, 36.0  # the finest smoothing nside 256 resolves (galaxy_min_nside)


def _window(fwhm_arcmin: float, lmax: int) -> np.ndarray:
    """Gaussian b_l^2 written out (not healpy's gauss_beam): exp(-l (l + 1) sigma^2), sigma = FWHM / sqrt(8 ln 2)."""
    sigma = np.radians(fwhm_arcmin / 60.0) / np.sqrt(8.0 * np.log(2.0))
    ell = np.arange(lmax + 1)
    return np.exp(-ell * (ell + 1.0) * sigma**2)


def _fit(ell: np.ndarray, cl: np.ndarray) -> tuple[float, float]:
    """Least-squares (slope n, log-amplitude at l = 400) of ln C_l = ln A + n ln(l / 400), weights 2l + 1."""
    w = 2.0 * ell + 1.0
    x, y = np.log(ell / 400.0), np.log(cl)
    n, ln_a = np.polyfit(x, y, 1, w=np.sqrt(w))
    return float(n), float(ln_a)


def _slope_sigma(ell: np.ndarray, f_sky: float = 1.0) -> float:
    """Cosmic-variance sigma of the fitted slope: var(ln C_l) = 2 / ((2l + 1) f_sky) for each l."""
    w = (2.0 * ell + 1.0) * f_sky / 2.0
    x = np.log(ell)
    return float(1.0 / np.sqrt(np.sum(w * (x - np.average(x, weights=w)) ** 2)))


@pytest.fixture(scope="module")
def default_alm():
    return galaxy30(nside=128, seed=1234, fwhm_deg=1.2).alm(383)  # the defaults, written out


@pytest.fixture(scope="module")
def fine_alm():
    sky = build_sky(SkyConfig(nside=FINE_NSIDE, fwhm_arcmin=FINE_FWHM_ARCMIN))  # the configuration's path
    return sky.alm(3 * FINE_NSIDE - 1)


def test_default_sky_unchanged(default_alm):
    # the configuration's default (72 arcmin, 72 / 60 == 1.2 exactly) is galaxy30's explicit default
    assert SkyConfig().fwhm_arcmin == 72.0
    np.testing.assert_array_equal(build_sky(SkyConfig()).alm(383), default_alm)


def test_block_evaluation_is_the_whole_map_bit_for_bit():
    p = Galaxy30Params()
    whole = _combine(galaxy_components(64, 95, 7, p), p)
    for block in (1000, 4096, 7777):  # 49152 pixels: many blocks, and ragged last ones
        np.testing.assert_array_equal(_raw_map(64, 95, 7, p, block=block), whole)


def test_random_field_continues_its_power_law():
    """g at lmax 1535: the calibrated band's a_lm, unit rms there, and C_l ~ l^-3 continued above it."""
    p = Galaxy30Params()
    low = galaxy_random_alm(CALIBRATION_LMAX, 1234, p)
    high = galaxy_random_alm(1535, 1234, p)
    ls = hp.Alm.getlm(1535)[0]
    np.testing.assert_array_equal(high[ls <= CALIBRATION_LMAX], low)  # ell-major draws, band normalisation
    cl = hp.alm2cl(high)
    ell = np.arange(cl.size)
    band = slice(p.random_lmin, CALIBRATION_LMAX + 1)
    assert np.sum((2 * ell[band] + 1) * cl[band]) / (4.0 * np.pi) == pytest.approx(1.0, rel=1e-12)
    # a Gaussian isotropic field: var(ln C_l) = 2 / (2l + 1) at large l, so 4 sigma is a fair bound
    hi = np.arange(400, 1536)
    n_hi, _ = _fit(hi, cl[hi])
    assert abs(n_hi - p.random_slope) < 4.0 * _slope_sigma(hi), n_hi
    # the amplitude above the band is the band's own (slope fixed at -3), within the two ranges' cosmic variance
    lo = np.arange(100, CALIBRATION_LMAX + 1)

    def amp(r: np.ndarray) -> float:  # mean ln(C_l l^3): the log-amplitude of an l^-3 law
        return float(np.average(np.log(cl[r] * r**3.0), weights=2 * r + 1.0))

    sigma = np.sqrt(2.0 / np.sum(2 * lo + 1.0) + 2.0 / np.sum(2 * hi + 1.0))
    assert abs(amp(hi) - amp(lo)) < 4.0 * sigma, (amp(hi), amp(lo), sigma)


def test_fine_sky_spectrum_continues_the_default_law(default_alm, fine_alm):
    """C_l of the nside-256, 36' sky / b_l^2 at 400 <= l <= 3 sigma_l follows the default sky's law (100..383)."""
    cl_def = hp.alm2cl(default_alm) / _window(72.0, 383)
    lo = np.arange(100, 384)
    n_def, ln_a_def = _fit(lo, cl_def[lo])
    sigma_l = np.sqrt(8.0 * np.log(2.0)) / np.radians(FINE_FWHM_ARCMIN / 60.0)
    hi = np.arange(400, int(3.0 * sigma_l) + 1)
    cl = hp.alm2cl(fine_alm)[hi] / _window(FINE_FWHM_ARCMIN, hi[-1])[hi]
    n_hi, ln_a_hi = _fit(hi, cl)
    # the Galaxy's small scales live in the disk: cosmic variance of an effective sky fraction
    # f = <T^2>^2 / <T^4> of the map (the weight of a modulated field), not of the whole sphere
    t = hp.alm2map(fine_alm, FINE_NSIDE, pixwin=False)
    f_sky = np.mean(t**2) ** 2 / np.mean(t**4)
    tol = 4.0 * np.hypot(_slope_sigma(hi, f_sky), _slope_sigma(lo, f_sky))
    assert abs(n_hi - n_def) < tol, (n_hi, n_def, tol, f_sky)
    # amplitude at l = 400: the default's law extrapolated, within 20 % (its own band-limit aliasing
    # lifts the default's C_l near l = 383 by ~10 %, measured against nside 512; cosmic variance adds ~5 %)
    assert abs(ln_a_hi - ln_a_def) < np.log(1.2), (np.exp(ln_a_hi - ln_a_def), n_hi, n_def)


def test_fine_sky_is_positive(fine_alm, default_alm):
    # built through the positivity check already; its map at its own pixels stays above 0 K, its minimum
    # (at high latitude, set by the smooth halo, ~0.05 mK) the default's within 5 % (measured 1.6 %)
    m = hp.alm2map(fine_alm, FINE_NSIDE, pixwin=False)
    m0 = hp.alm2map(default_alm, 128, pixwin=False)
    assert m.min() > 0.0
    assert m.min() == pytest.approx(m0.min(), rel=0.05)


def test_large_scales_agree_with_the_default(default_alm, fine_alm):
    """2 <= l < 100, both at 72': the a_lm agree within 1 % (rms over those l, relative; measured 0.15 %)."""
    lmax = 99
    ls = hp.Alm.getlm(lmax)[0]
    a0 = hp.resize_alm(default_alm, 383, 383, lmax, lmax)
    a1 = hp.resize_alm(fine_alm, 767, 767, lmax, lmax)
    a1 = hp.almxfl(a1, np.sqrt(_window(72.0, lmax) / _window(FINE_FWHM_ARCMIN, lmax)))
    sel = ls >= 2
    # the random field's l <= 99 a_lm are the same bits (test above); what changes is the model grid
    # (2 nside) and the power aliased from above the band limit, both at small scales: 1 % bounds them
    rel = np.sqrt(np.sum(np.abs(a1[sel] - a0[sel]) ** 2) / np.sum(np.abs(a0[sel]) ** 2))
    assert rel < 0.01, rel


@pytest.mark.parametrize("items, key", [
    (["sky.fwhm_arcmin=9.9", "sky.nside=1024"], "sky.fwhm_arcmin"),     # below 10 arcmin
    (["sky.fwhm_arcmin=80.0"], "sky.fwhm_arcmin"),                      # above the default
    (["sky.fwhm_arcmin=10.0", "sky.nside=512"], "sky.nside"),           # 10' needs nside 1024
    (["sky.fwhm_arcmin=71.0"], "sky.nside"),                            # below 72' needs nside 256
    (["sky.nside=2048"], "sky.nside"),                                  # galaxy30's cap
    (['sky.source="cmb_pol"', "sky.fwhm_arcmin=30.0", "sky.nside=512"], "sky.fwhm_arcmin"),  # galaxy only
    (['sky.fwhm_arcmin="10"'], "sky.fwhm_arcmin"),                      # a number
])
def test_fwhm_key_refused_in_one_line(items, key):
    with pytest.raises(ConfigError) as err:
        apply_overrides(RunConfig(), items)
    assert err.value.key == key and "\n" not in str(err.value)


def test_fwhm_key_accepted_range():
    # 72 * 128 / nside: the smoothing each nside resolves as the default sky does
    assert [galaxy_min_nside(f) for f in (72.0, 36.0, 18.0, 10.0, 35.9)] == [128, 256, 512, 1024, 512]
    cfg = apply_overrides(RunConfig(), ["sky.fwhm_arcmin=10.0", "sky.nside=1024"])
    assert (cfg.sky.fwhm_arcmin, cfg.sky.nside) == (10.0, 1024)
    pol = apply_overrides(RunConfig(), ['sky.source="galaxy30_pol"', "sky.fwhm_arcmin=18", "sky.nside=512"])
    assert pol.sky.fwhm_arcmin == 18.0
    assert apply_overrides(RunConfig(), ["sky.nside=16"]).sky.fwhm_arcmin == 72.0  # low nside at the default
