"""Harmonic engine against analytic cases (independent of the engine's own output)."""
import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.beams.base import Pattern
from gsc_harmonic.beams.expand import region_beam_alm
from gsc_harmonic.beams.regions import (
    Region,
    pattern_norm,
    region_integral,
    split_regions,
)
from gsc_harmonic.conventions import euler_to_frames, pattern_coords
from gsc_harmonic.convolve.harmonic import (
    HarmonicEngine,
    HarmonicSettings,
    interpolator_memory_bytes,
)
from gsc_harmonic.sky.base import Sky


class FlatGaussian(Pattern):
    """exp(-theta^2 / 2 sigma^2) (1 + a sin(theta) cos(phi - phi0)) on the full sphere (smooth at the pole)."""

    def __init__(self, fwhm, a=0.0, phi0=0.0):
        self.sigma = fwhm / np.sqrt(8 * np.log(2))
        self.a, self.phi0 = a, phi0
        self.name = "flat-gaussian"

    def _power(self, theta, phi):
        return np.exp(-0.5 * (theta / self.sigma) ** 2) * (1 + self.a * np.sin(theta) * np.cos(phi - self.phi0))


class Linear(Pattern):
    """J = 1 + theta / 1 rad, with (declared) grid breaks every 0.5 deg."""

    name = "linear"
    theta_breaks = np.radians(np.arange(0, 180.01, 0.5))

    def _power(self, theta, phi):
        return 1.0 + theta


def _random_sky(rng, lmax, slope=0.0):
    ell = np.arange(lmax + 1)
    cl = np.where(ell > 0, (np.maximum(ell, 1) / 10.0) ** slope, 1.0) * 1e-6
    # drawn with our rng (healpy's synalm uses the global numpy state)
    n = hp.Alm.getsize(lmax)
    ls, ms = hp.Alm.getlm(lmax, np.arange(n))
    amp = np.sqrt(cl[ls] / 2)
    alm = amp * (rng.normal(size=n) + 1j * rng.normal(size=n))
    alm[ms == 0] = np.sqrt(2) * alm[ms == 0].real
    return Sky(alm=alm, name="random")


def test_region_edges_integrated_exactly():
    # Edges at 1.23 deg and 4.97 deg fall inside 0.5-deg grid cells; the integral of 1 + theta
    # over the band is analytic: 2 pi [(-cos t) + (sin t - t cos t)]_a^b.  Any cell counted whole
    # or dropped would be an error ~ 1e-3 relative; GL on split pieces gives round-off.
    a, b = np.radians(1.23), np.radians(4.97)
    region = Region("band", Linear(), a, b)
    f = lambda t: -np.cos(t) + np.sin(t) - t * np.cos(t)
    assert region_integral(region) == pytest.approx(2 * np.pi * (f(b) - f(a)), rel=1e-12)


def test_beam_alm_monopole_is_integral():
    region = Region("all", FlatGaussian(np.radians(2.0), a=0.4), 0.0, np.pi)
    blm, integral = region_beam_alm(region, 64, 2)
    assert blm[0].real * np.sqrt(4 * np.pi) == pytest.approx(integral, rel=1e-13)
    sigma = np.radians(2.0) / np.sqrt(8 * np.log(2))
    # small-angle integral of the Gaussian, corrections O(sigma^2) ~ 1e-4
    assert integral == pytest.approx(2 * np.pi * sigma**2, rel=3e-4)


def test_axisymmetric_gaussian_equals_healpy_smoothing(rng):
    lmax, nside = 96, 64
    sky = _random_sky(rng, lmax)
    fwhm = np.radians(3.0)
    pattern = FlatGaussian(fwhm)
    region = Region("all", pattern, 0.0, np.pi)
    eng = HarmonicEngine(sky, [region], HarmonicSettings(lmax=lmax, kmax=0, epsilon=1e-9))
    pix = rng.choice(hp.nside2npix(nside), 500, replace=False)
    theta, phi = hp.pix2ang(nside, pix)
    got = eng.convolve_pointing(np.stack([theta, phi, rng.uniform(-np.pi, np.pi, pix.size)], -1))["all"]
    # the exact window of the flat Gaussian on the sphere differs from healpy.gauss_beam by
    # O(sigma^2) ~ 1e-4 at these l; use the engine-independent Legendre transform of the pattern
    x, w = np.polynomial.legendre.leggauss(400)
    t = 0.5 * np.pi * (x + 1)
    wt = 0.5 * np.pi * w * np.sin(t)
    jt = pattern.power(t, 0 * t)
    from scipy.special import eval_legendre
    bl = np.array([np.sum(wt * jt * eval_legendre(ell, np.cos(t))) for ell in range(lmax + 1)])
    bl /= bl[0]
    smoothed = hp.alm2map(hp.almxfl(sky.alm(lmax), bl), nside, lmax=lmax, pixwin=False)[pix]
    rms = np.std(smoothed)
    np.testing.assert_allclose(got, smoothed, atol=1e-7 * rms)
    # healpy.smoothing with gauss_beam agrees to the flat/spherical difference (5e-4 of rms)
    hps = hp.smoothing(hp.alm2map(sky.alm(lmax), nside, lmax=lmax), fwhm=fwhm, lmax=lmax, use_pixel_weights=False,
                       iter=0)
    assert np.max(np.abs(got - hp.alm2map(hp.smoothalm(sky.alm(lmax), fwhm=fwhm, inplace=False), nside,
                                          lmax=lmax)[pix])) < 5e-4 * rms
    assert np.max(np.abs(got - hps[pix])) < 5e-2 * rms  # map->alm round trip at nside 64 limits this one


def test_point_source_gives_pattern_value(rng):
    # A narrow Gaussian source (sigma_s = 0.1 deg, total flux T0 * Omega_s) seen by a broad
    # asymmetric pattern (sigma = 20 deg, 1 + 0.9 sin(theta) cos(phi - 0.7)): G = J(theta_bf, phi_bf of the source)
    # * T0 Omega_s / integral J, up to the smoothing of J by the source, (sigma_s^2/2) lap J / J <~ 1e-4 here; the
    # sky is truncated at lmax = 400, harmless because J has no power there.
    lmax = 400
    sig_s = np.radians(0.1)
    src = np.array([0.3, -0.2, 0.9])
    src /= np.linalg.norm(src)
    th_s, ph_s = hp.vec2ang(src)
    bl = np.exp(-0.5 * np.arange(lmax + 1) * (np.arange(lmax + 1) + 1) * sig_s**2)
    # a_lm of flux F at n0 smoothed: a_lm = F b_l Y*_lm(n0)
    alm = np.zeros(hp.Alm.getsize(lmax), dtype=complex)
    from scipy.special import sph_harm_y
    ls, ms = hp.Alm.getlm(lmax)
    alm = np.conj(sph_harm_y(ls, ms, th_s[0], ph_s[0])) * bl[ls]
    sky = Sky(alm=alm, name="source")  # flux 1 K sr
    pattern = FlatGaussian(np.radians(20.0) * np.sqrt(8 * np.log(2)), a=0.9, phi0=0.7)
    region = Region("all", pattern, 0.0, np.pi)
    eng = HarmonicEngine(sky, [region], HarmonicSettings(lmax=lmax, kmax=2, epsilon=1e-8))
    ptg = np.array([[1.0, 0.2, 0.3], [0.6, 5.5, -2.0], [1.3, 0.9, 1.1]])
    got = eng.convolve_pointing(ptg)["all"]
    norm = region_integral(region)
    for p, g in zip(ptg, got):
        tb, pb = pattern_coords(euler_to_frames(*p), src)
        expect = pattern.power(tb, pb) / norm
        assert g == pytest.approx(expect, rel=5e-4), (p, g, expect)


def test_regions_sum_to_whole(rng):
    lmax = 64
    sky = _random_sky(rng, lmax)
    pattern = FlatGaussian(np.radians(4.0), a=0.3, phi0=1.0)
    whole = [Region("all", pattern, 0.0, np.pi)]
    parts = split_regions(pattern, edges=np.radians([1.2, 5.0]))
    st = HarmonicSettings(lmax=lmax, kmax=4, epsilon=1e-10)
    ptg = np.stack([rng.uniform(0, np.pi, 300), rng.uniform(0, 2 * np.pi, 300), rng.uniform(-np.pi, np.pi, 300)], -1)
    g_whole = HarmonicEngine(sky, whole, st).convolve_pointing(ptg)["all"]
    g_parts = HarmonicEngine(sky, parts, st).convolve_pointing(ptg)
    total = sum(g_parts.values())
    # b_lk of the parts add to the whole's to quadrature round-off; interpolation at eps = 1e-10
    np.testing.assert_allclose(total, g_whole, atol=1e-8 * np.max(np.abs(g_whole)))
    assert np.max(np.abs(g_parts["far"])) > 1e-3 * np.max(np.abs(g_whole))  # every part contributes


def test_apodised_split_sums_to_whole():
    pattern = FlatGaussian(np.radians(4.0), a=0.3)
    sharp = split_regions(pattern, edges=np.radians([1.2, 5.0]))
    smooth = split_regions(pattern, edges=np.radians([1.2, 5.0]), apodise=np.radians(0.4))
    theta = np.radians(np.linspace(0, 180, 20001))
    w = sum(r.power(theta, 0.3 * np.ones_like(theta)) for r in smooth)
    np.testing.assert_allclose(w, pattern.power(theta, 0.3), rtol=1e-14)
    assert pattern_norm(smooth) == pytest.approx(pattern_norm(sharp), rel=1e-12)


def test_float32_path_close_to_float64(rng):
    lmax = 64
    sky = _random_sky(rng, lmax)
    region = [Region("all", FlatGaussian(np.radians(5.0), a=0.3), 0.0, np.pi)]
    ptg = np.stack([rng.uniform(0, np.pi, 200), rng.uniform(0, 2 * np.pi, 200), rng.uniform(-np.pi, np.pi, 200)], -1)
    g64 = HarmonicEngine(sky, region, HarmonicSettings(lmax, 4, 1e-9)).convolve_pointing(ptg)["all"]
    g32 = HarmonicEngine(sky, region, HarmonicSettings(lmax, 4, 1e-5, "float32", nthreads=1)).convolve_pointing(ptg)["all"]
    # float32 bottoms out near 1e-5..1e-4 of the signal scale (the engine's module docstring)
    assert np.max(np.abs(g32 - g64)) < 1e-4 * np.max(np.abs(g64))
    assert np.max(np.abs(g32 - g64)) > 0  # really a different path


def test_chunked_interpolation_equals_one_call(rng):
    # 103 samples in calls of at most 10: 11 calls of 9 or 10 samples (bounds n i // calls), the
    # last one ending the array; every sample is interpolated independently by ducc0, so the
    # chunked result is the single call's bit for bit (nthreads = 1: one summation order)
    lmax = 32
    sky = _random_sky(rng, lmax)
    regions = split_regions(FlatGaussian(np.radians(5.0), a=0.3, phi0=0.5), edges=np.radians([3.0]))
    eng = HarmonicEngine(sky, regions, HarmonicSettings(lmax, 4, 1e-8, nthreads=1))
    n = 103
    ptg = np.stack([rng.uniform(0, np.pi, n), rng.uniform(0, 2 * np.pi, n), rng.uniform(-np.pi, np.pi, n)], -1)
    one = eng.convolve_pointing(ptg.reshape(n, 1, 3))
    eng.chunk = 10
    several = eng.convolve_pointing(ptg.reshape(n, 1, 3))
    for r in regions:
        assert several[r.name].shape == (n, 1)
        assert np.all(np.abs(one[r.name]) > 0)  # a skipped call would leave np.empty's garbage or zeros
        np.testing.assert_array_equal(several[r.name], one[r.name], err_msg=r.name)


def test_settings_validation():
    with pytest.raises(ValueError, match="kmax"):
        HarmonicSettings(lmax=10, kmax=11)
    with pytest.raises(ValueError, match="epsilon"):
        HarmonicSettings(lmax=10, kmax=2, epsilon=0.5)
    with pytest.raises(ValueError, match="precision"):
        HarmonicSettings(lmax=10, kmax=2, precision="half")


def test_memory_estimate_grows_with_kmax():
    small = interpolator_memory_bytes(128, 8, 1e-5)
    big = interpolator_memory_bytes(128, 64, 1e-5)
    assert big > 5 * small > 0
