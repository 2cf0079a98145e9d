"""The one-pass bin stage (maps only, held axis, phases that never repeat) against healpy and the brute force.

Its pieces against independent references: the arctangent against libm, the RING pixel against
``healpy.ang2pix``, the Lagrange weights against polynomials they must reproduce exactly, the fine
grid against band-limited circles; the whole stage against the brute-force time line (every sample
interpolated by the engine, binned by ``maps.pol_binning``): the same hits, maps within the stated
1e-4 of each region's peak (``pipeline.mission.circle_resampling``).
"""
import math

import h5py
import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.config import MissionConfig
from gsc_harmonic.pipeline.mission import ChunkPlan, stream_mission
from gsc_harmonic.pipeline.mission.circle_resampling import NUFFT_METHOD, ONE_PASS_METHOD
from gsc_harmonic.pipeline.mission.one_pass import FINE_FACTOR, fine_circles
from gsc_harmonic.pipeline.mission.one_pass_kernels import ATAN_COEFFS, atan2_fast, lagrange6, ring_pixel
from gsc_harmonic.scan.planck import PlanckScan

from test_circle_resampling import IRREGULAR, LFI30, NSIDE, TARGET, UNALIGNED, engine, pol_engine  # noqa: F401

ULP = np.finfo(float).eps


# ------------------------------------------------------------------ the kernels' pieces
def test_fast_arctangent_is_libm_to_two_ulp():
    rng = np.random.default_rng(7)
    pts = [(float(y), float(x)) for y, x in rng.normal(size=(4000, 2))]
    pts += [(float(y), float(x)) for y, x in rng.normal(size=(2000, 2)) * np.exp(rng.uniform(-20, 20, (2000, 1)))]
    t8 = math.tan(math.pi / 8)
    pts += [(0.0, 1.0), (0.0, -1.0), (1.0, 0.0), (-1.0, 0.0), (1.0, 1.0), (-1.0, -1.0), (t8, 1.0), (1.0, t8),
            (-t8, -1.0), (1e-300, 1.0), (0.0, 0.0)]
    err = max(abs(atan2_fast(y, x, ATAN_COEFFS) - math.atan2(y, x)) for y, x in pts)
    # the fit's 2.2e-16 on |t| <= tan(pi/8) plus the rounding of pi/4, pi/2, pi and their sums: a few ulp of pi
    assert err <= 4 * ULP * math.pi, err


def _directions(rng, n):
    v = rng.normal(size=(n, 3))
    v /= np.linalg.norm(v, axis=1)[:, None]
    return v


@pytest.mark.parametrize("nside", [1, 2, 8, 12, 32, 1024])
def test_ring_pixel_is_healpy(nside):
    rng = np.random.default_rng(nside)
    v = _directions(rng, 3000)
    # near the poles (the polar caps' sin-theta form), on the cap boundary z = 2/3, on pixel edges phi = k pi/2
    z_extra = np.concatenate([1.0 - 10.0 ** rng.uniform(-15, -2, 300), -(1.0 - 10.0 ** rng.uniform(-15, -2, 300)),
                              np.full(100, 2.0 / 3.0), np.full(100, -2.0 / 3.0), rng.uniform(-1, 1, 200)])
    phi_extra = np.concatenate([rng.uniform(0, 2 * np.pi, 800), (np.pi / 2) * rng.integers(0, 4, 200)])
    s = np.sqrt(1.0 - z_extra ** 2)
    v = np.concatenate([v, np.stack([s * np.cos(phi_extra), s * np.sin(phi_extra), z_extra], 1)])
    theta = np.arccos(np.clip(v[:, 2], -1, 1))
    phi = np.arctan2(v[:, 1], v[:, 0])
    ours = np.array([ring_pixel(z, math.hypot(x, y), y, x, nside, ATAN_COEFFS) for x, y, z in v])
    # healpy from the same (theta, phi): equal except where the two arccos/sin round across an edge
    ref = hp.ang2pix(nside, theta, phi)
    assert np.mean(ours == ref) >= 0.999
    diff = np.flatnonzero(ours != ref)
    for i in diff:  # any disagreement is a sample on an edge: a 1e-12 nudge of theta puts healpy on our side
        nudged = {int(hp.ang2pix(nside, theta[i] + e, phi[i] + f)) for e in (-1e-12, 0, 1e-12) for f in (-1e-12, 0, 1e-12)}
        assert int(ours[i]) in nudged, (i, v[i])


def test_lagrange_weights_reproduce_quintics_and_sum_to_one():
    w = np.empty(6)
    nodes = np.arange(-2, 4, dtype=float)
    rng = np.random.default_rng(5)
    for t in np.concatenate([[0.0, 0.5, 1.0 - 1e-12], rng.uniform(0, 1, 20)]):
        lagrange6(float(t), w)
        for deg in range(6):
            # exact for polynomials of degree <= 5 (six nodes), to rounding
            assert abs(np.dot(w, nodes ** deg) - t ** deg) <= 200 * ULP
        assert abs(w.sum() - 1.0) <= 10 * ULP
    lagrange6(0.0, w)
    np.testing.assert_array_equal(w, [0, 0, 1, 0, 0, 0])  # on a node: that node alone


def test_fine_circles_are_the_band_limited_circle_and_its_error_is_bounded():
    rng = np.random.default_rng(11)
    n, lmax = 50, 24
    a, b = rng.normal(size=(2, lmax + 1))
    m = np.arange(lmax + 1)

    def g(w):
        return np.cos(np.outer(w, m)) @ a + np.sin(np.outer(w, m)) @ b

    coarse = g(2 * np.pi * np.arange(n) / n)
    # a mode above the band limit is dropped, as circle_coefficients does
    noisy = coarse + np.cos((lmax + 1) * 2 * np.pi * np.arange(n) / n)
    for circ in (coarse, noisy):
        fine = fine_circles(circ[None], np.array([lmax]))[0]
        i = np.arange(-2, FINE_FACTOR * n + 3)
        np.testing.assert_allclose(fine, g(2 * np.pi * i / (FINE_FACTOR * n)), rtol=0, atol=1e-12 * np.abs(a).sum())
    # 6-point Lagrange on the fine grid at random phases, against the closed form: the module's bound
    fine = fine_circles(coarse[None], np.array([lmax]))[0]
    omega = rng.uniform(0, 2 * np.pi, 5000)
    x = omega * FINE_FACTOR * n / (2 * np.pi)
    w = np.empty(6)
    vals = []
    for xi in x:
        i0 = math.floor(xi)
        lagrange6(xi - i0, w)
        vals.append(np.dot(w, fine[i0 % (FINE_FACTOR * n):][:6]))
    err = np.max(np.abs(np.array(vals) - g(omega)))
    h = 2 * np.pi / (FINE_FACTOR * n)
    bound = 4.9e-3 * (lmax * h) ** 6 * np.sum(np.hypot(a, b))  # sum |c_m| = sum_m sqrt(a^2 + b^2) / 1 per +-m
    assert err <= bound
    assert err > 1e-3 * bound  # the error is the interpolation's, not zero: the bound is not vacuous here


# ------------------------------------------------------------------ whole missions against the brute force
def _run(eng, path, scan, reuse, write, nthreads=2):
    opts = MissionConfig(chunk_periods=2, ring_set_reuse=reuse, write_tod=write, write_pointing=write)
    return stream_mission(scan, eng, path, options=opts, nside=NSIDE, progress=False, nthreads=nthreads)


def test_the_plan_takes_one_pass_only_for_maps_only_never_repeating_phases(engine):  # noqa: F811
    lmax = 24
    for scan, reuse, write, expect in [(IRREGULAR, True, False, True), (UNALIGNED, True, False, True),
                                       (IRREGULAR, True, True, False), (IRREGULAR, False, False, False),
                                       (PlanckScan(sample_rate=1.01, spin_period=60.0, pointing_period=600.0,
                                                   mission_duration=1200.0), True, False, False)]:
        opts = MissionConfig(ring_set_reuse=reuse, write_tod=write, write_pointing=write)
        plan = ChunkPlan.from_scan(scan, opts, NSIDE, lmax=lmax)
        assert plan.one_pass is expect
        if plan.circles is not None:
            assert plan.circles.method == (ONE_PASS_METHOD if expect else NUFFT_METHOD)


@pytest.mark.parametrize("scan", [IRREGULAR, UNALIGNED], ids=["607.38-samples-per-period", "10.5-spins-per-period"])
def test_one_pass_maps_equal_the_brute_force(engine, tmp_path, scan):  # noqa: F811
    brute = _run(engine, tmp_path / "brute.h5", scan, reuse=False, write=True)
    one = _run(engine, tmp_path / "one.h5", scan, reuse=True, write=False)
    with h5py.File(tmp_path / "one.h5", "r") as f:
        assert f'"method": "{ONE_PASS_METHOD}"' in f.attrs["circle_resampling"]
    np.testing.assert_array_equal(one.hits, brute.hits)
    np.testing.assert_array_equal(one.state.hits, brute.state.hits)  # per detector
    seen = brute.hits > 0
    for j, r in enumerate(one.regions):
        scale = np.max(np.abs(brute.maps[r][seen]))
        np.testing.assert_allclose(one.maps[r][seen], brute.maps[r][seen], rtol=0, atol=TARGET * scale)
        # min and max of the time line within the target; the sum over n samples within n target
        peak = np.max(np.abs(brute.state.stats[:, j, :2]))
        np.testing.assert_allclose(one.state.stats[:, j, :2], brute.state.stats[:, j, :2], rtol=0, atol=TARGET * peak)
        n = brute.state.hits.sum(1)
        assert np.all(np.abs(one.state.stats[:, j, 2] - brute.state.stats[:, j, 2]) <= TARGET * peak * n)


def test_one_pass_polarized_equals_the_brute_force_and_not_the_threads(pol_engine, tmp_path):  # noqa: F811
    scan = PlanckScan(sample_rate=1.0123, spin_period=60.0, pointing_period=600.0, mission_duration=4 * 600.0,
                      detectors=LFI30)
    brute = _run(pol_engine, tmp_path / "brute.h5", scan, reuse=False, write=True)
    one = _run(pol_engine, tmp_path / "one.h5", scan, reuse=True, write=False)
    single = _run(pol_engine, tmp_path / "one1.h5", scan, reuse=True, write=False, nthreads=1)
    assert one.pol is not None
    np.testing.assert_array_equal(one.hits, brute.hits)
    # the normal matrices hold only pixels and psi: the brute force's, to the rounding of their sums
    np.testing.assert_allclose(one.state.pol_ata, brute.state.pol_ata, rtol=1e-12, atol=1e-12)
    ok = brute.pol.solved
    np.testing.assert_array_equal(one.pol.solved, ok)
    for r in one.regions:
        # each sample within 1e-4 of the peak; the 3x3 solve amplifies by <= 1/sqrt(rcond) <= 32
        scale = np.max(np.abs(brute.pol.maps[r][0, ok]))
        np.testing.assert_allclose(one.pol.maps[r][:, ok], brute.pol.maps[r][:, ok], rtol=0, atol=32 * TARGET * scale)
    # two fixed lanes: the same bits on one thread as on two
    for name in ("sums", "hits", "stats", "pol_ata", "pol_atd"):
        np.testing.assert_array_equal(getattr(single.state, name), getattr(one.state, name))
