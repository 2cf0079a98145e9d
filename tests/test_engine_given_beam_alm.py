"""HarmonicEngine handed precomputed b_lk (``beam_alm=``): the integral from b_00, the same G, the refusals.

The region's integral then comes from the monopole, integral_r J dOmega = sqrt(4 pi) Re b_00
(docs/conventions.md #10), checked here against an independent one-dimensional quadrature
(scipy) of Gaussian patterns and, through G, against a constant sky, whose signal is the sky's
temperature whatever the beam (conventions #11).
"""
import healpy as hp
import numpy as np
import pytest
from scipy.integrate import quad

from gsc_harmonic.beams.base import Pattern
from gsc_harmonic.beams.expand import region_beam_alm
from gsc_harmonic.beams.regions import Region, split_regions
from gsc_harmonic.convolve.harmonic import HarmonicEngine, HarmonicSettings
from gsc_harmonic.sky.base import Sky

DEG = np.pi / 180.0
LMAX, KMAX = 32, 4
EDGE = 3.0 * DEG  # two regions: [0, 3 deg] and [3 deg, 180 deg]


class TiltedGaussian(Pattern):
    """exp(-theta^2 / 2 sigma^2) (1 + a sin(theta) cos(phi - phi0)): the a-term integrates to 0 over phi."""

    def __init__(self, fwhm, a=0.3, phi0=0.4):
        self.sigma = fwhm / np.sqrt(8 * np.log(2))
        self.a, self.phi0 = a, phi0
        self.name = "tilted gaussian"

    def _power(self, theta, phi):
        return np.exp(-0.5 * (theta / self.sigma) ** 2) * (1 + self.a * np.sin(theta) * np.cos(phi - self.phi0))


class CoPolarGaussian(Pattern):
    """Co-polar (x) Gaussian with a cos(phi) tilt: I = J, local Q + iU = exp(-2 i phi) J (Q3 = I, U3 = 0)."""

    polarized = True

    def __init__(self, fwhm, a=0.3):
        self.sigma = fwhm / np.sqrt(8 * np.log(2))
        self.a = a
        self.name = "co-polar gaussian"

    def _power(self, theta, phi):
        return np.exp(-0.5 * (theta / self.sigma) ** 2) * (1 + self.a * np.sin(theta) * np.cos(phi))

    def _stokes(self, theta, phi):
        j = self._power(theta, phi)
        p = np.exp(-2j * phi) * j
        return np.stack([j, p.real, p.imag, np.zeros_like(j)])


def _sigma(fwhm):
    return fwhm / np.sqrt(8 * np.log(2))


def _analytic_integral(fwhm, lo, hi):
    """2 pi integral_lo^hi exp(-theta^2 / 2 sigma^2) sin(theta) dtheta (scipy, independent of the package)."""
    s = _sigma(fwhm)
    val, _ = quad(lambda t: np.exp(-0.5 * (t / s) ** 2) * np.sin(t), lo, hi, epsabs=0, epsrel=1e-13, limit=200,
                  points=[min(max(5 * s, lo), hi)])
    return 2 * np.pi * val


def _random_alm(rng, lmax, ncomp=1):
    n = hp.Alm.getsize(lmax)
    _, ms = hp.Alm.getlm(lmax, np.arange(n))
    alm = (rng.normal(size=(ncomp, n)) + 1j * rng.normal(size=(ncomp, n))) * 1e-3
    alm[:, ms == 0] = alm[:, ms == 0].real
    return alm[0] if ncomp == 1 else alm


def _ptg(rng, n=300):
    return np.stack([rng.uniform(0, np.pi, n), rng.uniform(0, 2 * np.pi, n), rng.uniform(-np.pi, np.pi, n)], -1)


def _given(regions, pol=False):
    return {r.name: region_beam_alm(r, LMAX, KMAX, nthreads=1, pol=pol) for r in regions}


def test_integral_from_b00_equals_quadrature_and_analytic():
    fwhm = 4.0 * DEG
    regions = split_regions(TiltedGaussian(fwhm), edges=[EDGE], names=["core", "rest"])
    given = _given(regions)
    eng = HarmonicEngine(Sky(alm=np.ones(hp.Alm.getsize(LMAX), complex), name="flat"), regions,
                         HarmonicSettings(LMAX, KMAX, 1e-8, nthreads=1),
                         beam_alm={k: v[0] for k, v in given.items()})
    bounds = {"core": (0.0, EDGE), "rest": (EDGE, np.pi)}
    for r in regions:
        # the same Gauss-Legendre nodes and weights as region_beam_alm's own sum of J w: only the
        # summation order differs (round-off ~1e-16 x sqrt(nodes)), hence 1e-13
        assert eng.integrals[r.name] == pytest.approx(given[r.name][1], rel=1e-13), r.name
        # scipy's adaptive quadrature to 1e-13, the ring quadrature exact to round-off on this smooth J
        assert eng.integrals[r.name] == pytest.approx(_analytic_integral(fwhm, *bounds[r.name]), rel=1e-10), r.name
        assert eng.timings[f"{r.name}/beam_alm_s"] == 0.0
    assert eng.norm == pytest.approx(_analytic_integral(fwhm, 0.0, np.pi), rel=1e-10)


def test_constant_sky_gives_its_temperature_with_given_blm(rng):
    # T = T0 everywhere (a_00 = sqrt(4 pi) T0): G_r = T0 integral_r J / integral J exactly (conventions #11),
    # whatever the pointing; the interpolation at epsilon = 1e-10 limits the agreement (1e-8 relative)
    fwhm, t0 = 4.0 * DEG, 2.7
    regions = split_regions(TiltedGaussian(fwhm), edges=[EDGE], names=["core", "rest"])
    alm = np.zeros(hp.Alm.getsize(LMAX), complex)
    alm[0] = np.sqrt(4 * np.pi) * t0
    eng = HarmonicEngine(Sky(alm=alm, name="flat"), regions, HarmonicSettings(LMAX, KMAX, 1e-10, nthreads=1),
                         beam_alm={k: v[0] for k, v in _given(regions).items()})
    g = eng.convolve_pointing(_ptg(rng, 50))
    whole = _analytic_integral(fwhm, 0.0, np.pi)
    np.testing.assert_allclose(g["core"] + g["rest"], t0, rtol=1e-8)
    np.testing.assert_allclose(g["core"], t0 * _analytic_integral(fwhm, 0.0, EDGE) / whole, rtol=1e-8)


def test_given_blm_gives_the_computed_engines_G_intensity(rng):
    regions = split_regions(TiltedGaussian(4.0 * DEG), edges=[EDGE], names=["core", "rest"])
    sky = Sky(alm=_random_alm(rng, LMAX), name="random")
    st = HarmonicSettings(LMAX, KMAX, 1e-10, nthreads=1)
    ptg = _ptg(rng)
    computed = HarmonicEngine(sky, regions, st)
    given = HarmonicEngine(sky, regions, st, beam_alm={"rest": _given(regions)["rest"][0]})  # one given, one not
    gc, gg = computed.convolve_pointing(ptg), given.convolve_pointing(ptg)
    for r in regions:
        # the same b_lk arrays; the norms differ by the integral's round-off (1e-16), so G agrees to 1e-12
        np.testing.assert_allclose(gg[r.name], gc[r.name], rtol=0, atol=1e-12 * np.max(np.abs(gc[r.name])))
    assert given.norm == pytest.approx(computed.norm, rel=1e-13)
    assert given.timings["rest/beam_alm_s"] == 0.0 and given.timings["core/beam_alm_s"] > 0.0


def test_given_blm_gives_the_computed_engines_G_polarized(rng):
    regions = [Region("pol", CoPolarGaussian(4.0 * DEG), 0.0, EDGE),
               Region("rest", TiltedGaussian(4.0 * DEG), EDGE, np.pi)]  # an intensity region beside it
    sky = Sky(alm=_random_alm(rng, LMAX, 3), name="random teb")
    st = HarmonicSettings(LMAX, KMAX, 1e-10, nthreads=1)
    ptg = _ptg(rng)
    blm = {"pol": region_beam_alm(regions[0], LMAX, KMAX, nthreads=1, pol=True)[0],
           "rest": region_beam_alm(regions[1], LMAX, KMAX, nthreads=1)[0]}
    computed, given = HarmonicEngine(sky, regions, st), HarmonicEngine(sky, regions, st, beam_alm=blm)
    assert given.ncomp == {"pol": 3, "rest": 1}
    gc, gg = computed.convolve_pointing(ptg), given.convolve_pointing(ptg)
    for r in regions:  # as for intensity: same arrays, norms equal to round-off
        np.testing.assert_allclose(gg[r.name], gc[r.name], rtol=0, atol=1e-12 * np.max(np.abs(gc[r.name])))
    # the polarization is really in the signal: E, B of the beam matter (a T-only beam changes G)
    t_only = blm["pol"].copy()
    t_only[1:] = 0
    g_t = HarmonicEngine(sky, regions, st, beam_alm={"pol": t_only}).convolve_pointing(ptg)["pol"]
    assert np.max(np.abs(g_t - gc["pol"])) > 1e-3 * np.max(np.abs(gc["pol"]))


def _bad_cases():
    nalm = hp.Alm.getsize(LMAX, KMAX)
    ok = np.full(nalm, 1e-4 + 0j)
    nan = ok.copy()
    nan[7] = np.nan
    return [
        ("unknown", {"nope": ok}, r"unknown region names \['nope'\]"),
        ("dtype", {"core": ok.real}, r"beam_alm\['core'\]: dtype float64 is not complex"),
        ("shape_3", {"core": np.stack([ok] * 3)}, rf"beam_alm\['core'\]: shape \(3, {nalm}\), expected \({nalm},\)"),
        ("shape_lmax", {"core": ok[:-1]}, rf"beam_alm\['core'\]: shape \({nalm - 1},\), expected \({nalm},\)"),
        ("shape_pol", {"pol": ok}, rf"beam_alm\['pol'\]: shape \({nalm},\), expected \(3, {nalm}\)"),
        ("nan", {"core": nan}, r"beam_alm\['core'\]: 1 non-finite values, the first \(?nan\+0j\)? at index \(7,\)"),
        ("negative", {"core": -ok}, r"beam_alm\['core'\]: b_00 = \(-0\.0001[+-]0j\) gives .* = -0\.000354.*> 0"),
        ("zero", {"core": 0 * ok}, r"beam_alm\['core'\]: b_00 = 0j gives .* = 0\.0, which must be > 0"),
    ]


@pytest.mark.parametrize("case, beam_alm, message", _bad_cases(), ids=[c[0] for c in _bad_cases()])
def test_refusals_name_region_field_and_value(rng, case, beam_alm, message):
    regions = [Region("core", TiltedGaussian(4.0 * DEG), 0.0, EDGE),
               Region("pol", CoPolarGaussian(4.0 * DEG), EDGE, np.pi)]
    sky = Sky(alm=_random_alm(rng, LMAX, 3), name="random teb")
    with pytest.raises(ValueError, match=message):
        HarmonicEngine(sky, regions, HarmonicSettings(LMAX, KMAX, 1e-6, nthreads=1), beam_alm=beam_alm)


def test_beam_alm_must_be_a_mapping():
    region = Region("core", TiltedGaussian(4.0 * DEG), 0.0, EDGE)
    sky = Sky(alm=np.zeros(hp.Alm.getsize(LMAX), complex), name="zero")
    with pytest.raises(TypeError, match=r"beam_alm must be a mapping region name -> b_lk, got list"):
        HarmonicEngine(sky, [region], HarmonicSettings(LMAX, KMAX, 1e-6, nthreads=1),
                       beam_alm=[np.ones(hp.Alm.getsize(LMAX, KMAX), complex)])
