"""HarmonicEngine's pointing checks and settings bounds (docs/conventions.md #8), against identities.

phi is a longitude: (theta, phi + 2 pi k, psi) is the same beam frame, so ``convolve_pointing`` (which
reduces phi into [0, 2 pi] for ducc0) must give the same G for any k; theta outside [0, pi], NaN and inf
are refused.  The bounds of HarmonicSettings are checked at their stated values.
"""
import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.beams.base import Pattern
from gsc_harmonic.beams.regions import Region, split_regions
from gsc_harmonic.conventions import euler_to_frames
from gsc_harmonic.convolve.harmonic import HarmonicEngine, HarmonicSettings
from gsc_harmonic.sky.base import Sky
from gsc_harmonic.sky.random import bandlimited_sky

DEG = np.pi / 180.0


class Lopsided(Pattern):
    """exp(-theta^2 / 2 s^2) (1 + 0.5 sin(theta) cos(phi - 0.4)): odd in azimuth, so G depends on phi and psi."""

    name = "lopsided"

    def _power(self, theta, phi):
        return np.exp(-0.5 * (theta / (5 * DEG)) ** 2) * (1.0 + 0.5 * np.sin(theta) * np.cos(phi - 0.4))


def _sky(rng, lmax):
    # C_l ~ 1 / (l + 1)^2, 1 mK rms: any band-limited sky serves these identities
    return bandlimited_sky(lmax, rng, spectrum=lambda ell: 1.0 / (ell + 1.0) ** 2, amplitude_K=1e-3)


@pytest.fixture(scope="module")
def engine():
    rng = np.random.default_rng(314)
    lmax = 24
    # J < 1e-7 beyond 30 deg: a small region keeps the b_lk quadrature cheap; norm given (no cover warning)
    eng = HarmonicEngine(_sky(rng, lmax), [Region("main", Lopsided(), 0.0, 30 * DEG)],
                         HarmonicSettings(lmax=lmax, kmax=4, epsilon=1e-10, nthreads=1), norm=0.05)
    n = 40
    ptg = np.stack([rng.uniform(0.05, np.pi - 0.05, n), rng.uniform(0, 2 * np.pi, n),
                    rng.uniform(-np.pi, np.pi, n)], -1)
    return eng, ptg


def test_phi_is_reduced_modulo_two_pi(engine):
    # the same frames (phi + 2 pi k) give the same G; the reduction's round-off (~1e-15 rad) moves G by
    # far less than 1e-10 of its scale, while a reduction modulo pi (or none: ducc0 asserts) is off at O(1)
    eng, ptg = engine
    ref = eng.convolve_pointing(ptg)["main"]
    scale = np.max(np.abs(ref))
    for k in (1.0, -1.0, 3.0):
        shifted = ptg + [0.0, 2 * np.pi * k, 0.0]
        np.testing.assert_allclose(eng.convolve_pointing(shifted)["main"], ref, rtol=0, atol=1e-10 * scale)
    # and the frames really are those of the reduced angles
    np.testing.assert_allclose(euler_to_frames(*(ptg[3] + [0, 2 * np.pi, 0])), euler_to_frames(*ptg[3]),
                               atol=1e-14)


@pytest.mark.parametrize("theta", [-1e-9, np.pi + 1e-9, np.pi + 2.0])  # the last: a [0, 2 pi] check lets it by
def test_theta_outside_zero_pi_is_refused(engine, theta):
    eng, ptg = engine
    bad = ptg[:3].copy()
    bad[1, 0] = theta
    with pytest.raises(ValueError, match="theta"):
        eng.convolve_pointing(bad)


def test_theta_on_the_poles_is_accepted(engine):
    # theta = 0 and pi exactly are in range: the beam centre on a pole (G finite)
    eng, ptg = engine
    ok = ptg[:2].copy()
    ok[0, 0], ok[1, 0] = 0.0, np.pi
    assert np.all(np.isfinite(eng.convolve_pointing(ok)["main"]))


def test_settings_bounds_are_inclusive():
    HarmonicSettings(lmax=10, kmax=10)  # kmax = lmax is allowed
    HarmonicSettings(lmax=10, kmax=0)
    HarmonicSettings(lmax=10, kmax=2, epsilon=1e-1)  # both epsilon bounds are inclusive
    HarmonicSettings(lmax=10, kmax=2, epsilon=1e-13)
    HarmonicSettings(lmax=10, kmax=2, epsilon=1e-6, precision="float32")  # float32's floor, inclusive
    for eps in (1.01e-1, 0.99e-13):
        with pytest.raises(ValueError, match="epsilon"):
            HarmonicSettings(lmax=10, kmax=2, epsilon=eps)
    with pytest.raises(ValueError, match="float32"):
        HarmonicSettings(lmax=10, kmax=2, epsilon=5e-7, precision="float32")
    with pytest.raises(ValueError, match="lmax"):
        HarmonicSettings(lmax=0, kmax=0)
    with pytest.raises(ValueError, match="nthreads"):
        HarmonicSettings(lmax=10, kmax=2, nthreads=-1)


def test_norm_must_be_positive(engine):
    eng, _ = engine
    for norm in (0.0, -1.0, np.inf):
        with pytest.raises(ValueError, match="norm"):
            HarmonicEngine(eng.sky, eng.regions, eng.settings, norm=norm)


def test_partial_cover_warns_and_full_cover_does_not(caplog):
    # the default norm (the regions' sum) is the whole pattern's only when the regions cover the sphere
    rng = np.random.default_rng(2)
    sky = _sky(rng, 8)
    st = HarmonicSettings(lmax=8, kmax=2, epsilon=1e-6, nthreads=1)
    regions = split_regions(Lopsided(), [2 * DEG, 10 * DEG])
    blm = np.zeros(hp.Alm.getsize(8, 2), complex)
    blm[0] = 1.0  # given b_lk (any with b_00 > 0): the quadrature is skipped, only the cover matters here
    given = {r.name: blm for r in regions}
    with caplog.at_level("WARNING", logger="gsc_harmonic.convolve.harmonic"):
        HarmonicEngine(sky, regions, st, beam_alm=given)
    assert "do not cover" not in caplog.text
    caplog.clear()
    with caplog.at_level("WARNING", logger="gsc_harmonic.convolve.harmonic"):
        HarmonicEngine(sky, regions[:2], st, beam_alm={k: given[k] for k in ("main", "intermediate")})
    assert "do not cover the sphere" in caplog.text


def test_polarized_region_with_kmax_below_two_warns(caplog):
    # a co-polar beam's polarization is its k = 2 (E, B) content: kmax = 1 cuts it (warned), kmax = 2 keeps it
    from gsc_harmonic.beams.analytic import PolarizedGaussianPattern

    rng = np.random.default_rng(4)
    n = hp.Alm.getsize(6)
    alm = (rng.normal(size=(3, n)) + 1j * rng.normal(size=(3, n))) * 1e-3
    alm[:, :7] = alm[:, :7].real  # m = 0 real
    sky = Sky(alm=alm, name="polarized")
    region = Region("main", PolarizedGaussianPattern(3 * DEG), 0.0, 15 * DEG)
    for kmax, warned in ((1, True), (2, False)):
        caplog.clear()
        with caplog.at_level("WARNING", logger="gsc_harmonic.convolve.harmonic"):
            eng = HarmonicEngine(sky, [region], HarmonicSettings(lmax=6, kmax=kmax, epsilon=1e-6, nthreads=1),
                                 norm=1.0)
        assert eng.ncomp == {"main": 3}
        assert ("polarized but kmax" in caplog.text) is warned, kmax
