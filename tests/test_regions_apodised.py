"""Region weights against their closed form, and Region.stokes against Region.power (docs/conventions.md #12, #36).

Apodised split of width w at edge e: the lower region's weight is 1 up to e - w/2, cos^2(pi (t - e + w/2) / 2w)
in the ramp [e - w/2, e + w/2] (the C1 raised cosine 0.5 + 0.5 cos), and 0 beyond; the upper region's is
1 minus that, so the weights add to 1.  ``Region.stokes`` masks I, Q, U and V with the same weight, on the
same closed interval [theta_lo, theta_hi] as ``Region.power``.
"""
import numpy as np
import pytest

from gsc_harmonic.beams.analytic import PolarizedGaussianPattern
from gsc_harmonic.beams.regions import split_regions

DEG = np.pi / 180.0


def _lower_weight(t, e, w):
    """Closed form of the weight below an apodised edge (written here, not taken from the package)."""
    x = (t - (e - 0.5 * w)) / w
    return np.where(x <= 0, 1.0, np.where(x >= 1, 0.0, np.cos(0.5 * np.pi * x) ** 2))


@pytest.fixture(scope="module")
def pattern():
    # polarized, elliptical, with a cross-polar lobe pair: I, Q, U, V all non-zero off the axes
    return PolarizedGaussianPattern(3.0 * DEG, 1.2, 0.3, cross_level=0.3, cross_phase_rad=0.8,
                                    cross_axis_rad=0.5)


def test_apodised_weights_are_the_raised_cosine(pattern):
    e1, e2, w = 1.2 * DEG, 5.0 * DEG, 0.4 * DEG
    main, mid, far = split_regions(pattern, [e1, e2], apodise=w)
    # supports: each ramp is shared by the two regions it joins
    np.testing.assert_allclose([main.theta_lo, main.theta_hi, mid.theta_lo, mid.theta_hi, far.theta_lo, far.theta_hi],
                               [0.0, e1 + w / 2, e1 - w / 2, e2 + w / 2, e2 - w / 2, np.pi], rtol=0, atol=1e-15)
    t = np.linspace(0.0, 8.0 * DEG, 1601)
    phi = np.full_like(t, 0.7)
    j = pattern.power(t, phi)
    expected = {"main": _lower_weight(t, e1, w),
                "intermediate": (1.0 - _lower_weight(t, e1, w)) * _lower_weight(t, e2, w),
                "far": 1.0 - _lower_weight(t, e2, w)}
    for r in (main, mid, far):
        # round-off of the two cosine forms: 1e-14 of J's peak (1 + cross lobes)
        np.testing.assert_allclose(r.power(t, phi), expected[r.name] * j, rtol=0, atol=1e-14, err_msg=r.name)
    assert main.power(e1, 0.7) == pytest.approx(0.5 * pattern.power(e1, 0.7), rel=1e-14)  # half way at the edge


def test_region_stokes_carry_the_region_weight(pattern):
    # (I, Q, U, V) of a region = the region's weight times the pattern's, I = Region.power bit for bit, at
    # interior points and on both ends of the support (closed interval, as for power); the regions add up
    # to the pattern's Stokes (#36) wherever the weights do (everywhere, for an apodised split)
    rng = np.random.default_rng(8)
    for apod in (0.0, 0.4 * DEG):
        regions = split_regions(pattern, [1.2 * DEG, 5.0 * DEG], apodise=apod)
        for r in regions:
            ends = np.array([r.theta_lo, r.theta_hi])
            t = np.concatenate([ends, rng.uniform(r.theta_lo, min(r.theta_hi, 10 * DEG), 200)])
            phi = rng.uniform(0, 2 * np.pi, t.size)
            st = r.stokes(t, phi)
            assert np.array_equal(st[0], r.power(t, phi)), r.name
            weight = np.ones_like(t) if r.taper is None else r.taper(t)
            # the same product as the region's I: equal to 1e-15 of the pattern's peak
            np.testing.assert_allclose(st, weight * pattern.stokes(t, phi), rtol=0, atol=1e-15, err_msg=r.name)
            if r.taper is None:  # the ends of a sharp region are inside it (J > 0 there short of theta = pi)
                assert np.all(st[0, :2][ends < 10 * DEG] > 0), r.name
        if apod > 0:
            t = rng.uniform(0, 10 * DEG, 500)
            phi = rng.uniform(0, 2 * np.pi, t.size)
            total = sum(r.stokes(t, phi) for r in regions)
            np.testing.assert_allclose(total, pattern.stokes(t, phi), rtol=0, atol=1e-14)
            assert np.max(np.abs(total[1:])) > 1e-2  # the polarized parts are there to be weighted


def test_apodise_width_limits():
    # each ramp must fit its regions: a middle region wider than w, the first and last wider than w / 2
    p = PolarizedGaussianPattern(3.0 * DEG)
    split_regions(p, [2.0 * DEG, 4.0 * DEG], apodise=1.99 * DEG)
    for edges, w in (([2.0 * DEG, 4.0 * DEG], 2.0 * DEG),  # middle gap = w: the two ramps would touch
                     ([2.0 * DEG, 4.0 * DEG], 2.5 * DEG),
                     ([1.0 * DEG, 9.0 * DEG], 2.0 * DEG),  # first gap = w / 2: the ramp would reach theta = 0
                     ([1.0 * DEG, 179.0 * DEG], 2.0 * DEG)):  # last gap = w / 2
        with pytest.raises(ValueError, match="wider than a region"):
            split_regions(p, edges, apodise=w)
    with pytest.raises(ValueError, match=">= 0"):
        split_regions(p, [1.0 * DEG], apodise=-1e-3)


def test_region_integral_is_kept_per_quadrature_setting():
    # J = 1 + 0.5 cos(4 phi) on the cap [0, 30 deg]: the exact integral is 2 pi (1 - cos 30 deg) (the cos 4 phi
    # term integrates to zero), which nphi = 720 azimuths give to round-off (1e-12); nphi = 4 azimuths alias
    # cos 4 phi onto a constant, giving exactly 1.5 times it.  Each setting has its own kept value.
    from gsc_harmonic.beams.analytic import PatternFromFunction
    from gsc_harmonic.beams.regions import Region, region_integral

    region = Region("cap", PatternFromFunction(lambda t, p: 1.0 + 0.5 * np.cos(4 * p), "quad"), 0.0, 30 * DEG)
    exact = 2 * np.pi * (1 - np.cos(30 * DEG))
    assert region_integral(region) == pytest.approx(exact, rel=1e-12)
    assert region_integral(region, nphi=4) == pytest.approx(1.5 * exact, rel=1e-12)
    assert region_integral(region) == pytest.approx(exact, rel=1e-12)


@pytest.mark.parametrize("edges", [[0.0, 5 * DEG], [-1 * DEG, 5 * DEG], [1.2 * DEG, np.pi], [5 * DEG, 1.2 * DEG],
                                   [1.2 * DEG, 1.2 * DEG]])
def test_edges_outside_the_open_interval_or_unordered_are_refused_by_name(edges):
    # an edge on a pole would make an empty region: split_regions refuses it itself, saying the rule
    p = PolarizedGaussianPattern(3.0 * DEG)
    with pytest.raises(ValueError, match=r"strictly increasing in \(0, 180\) deg"):
        split_regions(p, edges)
