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
from gsc_harmonic.pipeline.mission.one_pass import FINE_FACTOR, _pieces, fine_circles
from gsc_harmonic.maps.pixel_sums import stats_update
from gsc_harmonic.pipeline.mission.one_pass_kernels import _pole_cos_sin, lagrange_stencils, stencil_values
from gsc_harmonic.scan.phase_pieces import PIECE
from gsc_harmonic.scan.planck import PlanckScan
from gsc_harmonic.scan.pointing_kernels import atan2_fast, quaternion_angles, ring_pixels
from gsc_harmonic.scan.quaternions import quaternion_to_pointing

from test_circle_resampling import IRREGULAR, LFI30, NSIDE, TARGET, UNALIGNED, engine, pol_engine  # noqa: F401

ULP = np.finfo(float).eps


# ------------------------------------------------------------------ the kernels' pieces
def test_fast_arctangent_is_libm_to_a_few_ulp():
    rng = np.random.default_rng(7)
    pts = [(float(y), float(x)) for y, x in rng.normal(size=(4000, 2))]
    pts += [(float(y), float(x)) for y, x in rng.normal(size=(2000, 2)) * np.exp(rng.uniform(-20, 20, (2000, 1)))]
    t8 = math.tan(math.pi / 8)
    pts += [(0.0, 1.0), (0.0, -1.0), (1.0, 0.0), (-1.0, 0.0), (1.0, 1.0), (-1.0, -1.0), (t8, 1.0), (1.0, t8),
            (-t8, -1.0), (1e-300, 1.0), (0.0, 0.0)]
    err = max(abs(atan2_fast(y, x) - math.atan2(y, x)) for y, x in pts)
    # the fit's 2.2e-16 on |t| <= tan(pi/8) plus the rounding of pi/4, pi/2, pi and their sums: a few ulp of pi
    assert err <= 4 * ULP * math.pi, err


@pytest.mark.parametrize("nside", [1, 2, 8, 12, 32, 1024])
def test_ring_pixel_is_healpy(nside):
    rng = np.random.default_rng(nside)
    n = 20000
    theta = np.arccos(rng.uniform(-1, 1, n))
    # near the poles (the caps' 1 - |z| kept from sin^2(theta/2)), on the cap boundaries z = +-2/3, on the
    # zone edges phi = k pi / 2, phi just below 2 pi
    theta = np.concatenate([theta, 10.0 ** rng.uniform(-8, -1, 500), np.pi - 10.0 ** rng.uniform(-8, -1, 500),
                            np.full(200, np.arccos(2.0 / 3.0)), np.full(200, np.arccos(-2.0 / 3.0)),
                            np.arccos(rng.uniform(-1, 1, 300)), np.arccos(rng.uniform(-1, 1, 100))])
    phi = np.concatenate([rng.uniform(0, 2 * np.pi, n + 1400), (np.pi / 2) * rng.integers(0, 4, 300),
                          2 * np.pi - 10.0 ** rng.uniform(-15, -3, 100)])
    r1, r2 = np.cos(theta / 2) ** 2, np.sin(theta / 2) ** 2
    # any common positive factor of (r1, r2) and of (sin, cos) leaves the pixel as it is
    ours = ring_pixels(3.0 * r1, 3.0 * r2, 0.5 * np.sin(phi), 0.5 * np.cos(phi), nside)
    ref = hp.ang2pix(nside, theta, phi)
    diff = np.flatnonzero(ours != ref)
    # the two differ only where the angles' rounding falls on an edge: a 1e-12 nudge puts healpy on our side
    assert diff.size <= 0.002 * theta.size, diff.size
    for i in diff:
        nudged = {int(hp.ang2pix(nside, theta[i] + e, phi[i] + f)) for e in (-1e-12, 0, 1e-12)
                  for f in (-1e-12, 0, 1e-12)}
        assert int(ours[i]) in nudged, (i, theta[i], phi[i])


def _stencils(omega, n_fine):
    wts, idx = np.empty((6, omega.size)), np.empty(omega.size, dtype=np.int64)
    for k, w0 in enumerate(omega):  # one sample per call: any phases
        w1, i1 = np.empty((6, 1)), np.empty(1, dtype=np.int64)
        lagrange_stencils(1, float(w0), 0.0, n_fine / (2 * np.pi), n_fine, w1, i1)
        wts[:, k], idx[k] = w1[:, 0], i1[0]
    return wts, idx


def test_lagrange_stencils_reproduce_quintics_and_wrap():
    n_fine = 64
    rng = np.random.default_rng(5)
    omega = np.concatenate([[0.0, np.pi, 2 * np.pi - 1e-9, 2 * np.pi + 0.3, 9 * np.pi], rng.uniform(0, 20, 40)])
    wts, idx = _stencils(omega, n_fine)
    x = omega * (n_fine / (2 * np.pi))  # the stencils' own arithmetic, so that t is the same number
    i0 = np.floor(x)
    np.testing.assert_array_equal(idx, np.mod(i0, n_fine).astype(np.int64))
    nodes = np.arange(-2, 4, dtype=float)
    for deg in range(6):  # exact for polynomials of degree <= 5 (six nodes), to rounding
        np.testing.assert_allclose(nodes ** deg @ wts, (x - i0) ** deg, rtol=0, atol=300 * ULP)
    on_node, _ = _stencils(np.array([2 * np.pi * 5 / n_fine]), n_fine)
    np.testing.assert_allclose(on_node[:, 0], [0, 0, 1, 0, 0, 0], rtol=0, atol=1e-13)  # on a node: that node
    # the same stencils from a start phase and a step as one by one
    w2, i2 = np.empty((6, 50)), np.empty(50, dtype=np.int64)
    lagrange_stencils(50, 0.7, 0.05, n_fine / (2 * np.pi), n_fine, w2, i2)
    w1, i1 = _stencils(0.7 + 0.05 * np.arange(50), n_fine)
    np.testing.assert_array_equal(i2, i1)
    np.testing.assert_allclose(w2, w1, rtol=0, atol=1e-13)


def test_fine_circles_are_the_band_limited_circle_and_its_error_is_bounded():
    rng = np.random.default_rng(11)
    n, lmax = 50, 24
    a, b = rng.normal(size=(2, lmax + 1))
    m = np.arange(lmax + 1)

    def g(w):
        return np.cos(np.outer(w, m)) @ a + np.sin(np.outer(w, m)) @ b

    coarse = g(2 * np.pi * np.arange(n) / n)
    n_fine = FINE_FACTOR * n
    # a mode above the band limit is dropped, as circle_coefficients does
    noisy = coarse + np.cos((lmax + 1) * 2 * np.pi * np.arange(n) / n)
    for circ in (coarse, noisy):
        fine = fine_circles(circ[None], np.array([lmax]))[0]
        i = np.arange(-2, n_fine + 3)
        np.testing.assert_allclose(fine, g(2 * np.pi * i / n_fine), rtol=0, atol=1e-12 * np.abs(a).sum())
    # 6-point Lagrange on the fine grid at random phases, against the closed form: the module's bound
    fine = fine_circles(coarse[None], np.array([lmax]))[0]
    omega = rng.uniform(0, 2 * np.pi, 5000)
    wts, idx = _stencils(omega, n_fine)
    vals = np.empty(omega.size)
    stencil_values(omega.size, fine[:, None], wts, idx, vals[None])
    err = np.max(np.abs(vals - g(omega)))
    h = 2 * np.pi / n_fine
    bound = 4.9e-3 * (lmax * h) ** 6 * np.sum(np.hypot(a, b))  # sum over m of |c_m| + |c_-m| = hypot(a, b)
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
    # fixed lanes (eight here): the same bits on one thread as on two
    for name in ("sums", "hits", "stats", "pol_ata", "pol_atd"):
        np.testing.assert_array_equal(getattr(single.state, name), getattr(one.state, name))


@pytest.mark.parametrize("n", [0, 1, 3, 4, 7, 256])
def test_stats_update_is_min_max_sum_and_sum_of_squares(n):
    g = np.random.default_rng(n).normal(size=n) + 0.5
    st = np.array([np.inf, -np.inf, 2.0, 3.0])  # a running state: min and max compared, sums added to
    stats_update(n, g, st)
    ref = [min(np.inf, *g) if n else np.inf, max(-np.inf, *g) if n else -np.inf, 2.0 + g.sum(), 3.0 + (g * g).sum()]
    # min and max exactly; the sums in another order than numpy's pairwise one: a few ulp of the total
    assert st[0] == ref[0] and st[1] == ref[1]
    np.testing.assert_allclose(st[2:], ref[2:], rtol=1e-14, atol=0)


def test_psi_on_a_pole_of_the_map_frame_is_quaternion_to_pointing_s():
    # x = y = 0 (theta = 0) and w = z = 0 (theta = pi): psi from the one arctangent that is not atan2(0, 0)
    for q in ([math.cos(0.3), 0.0, 0.0, math.sin(0.3)], [0.0, math.sin(1.1), math.cos(1.1), 0.0],
              [-math.cos(2.0), 0.0, 0.0, math.sin(2.0)]):
        q = np.array(q)
        ab = np.stack([q, np.zeros(4)])  # q = 1 * A + 0 * B
        c, s = _pole_cos_sin(1.0, 0.0, ab)
        psi = quaternion_to_pointing(*q[:, None])[0, 2]
        assert abs(c - math.cos(2 * psi)) <= 4 * ULP and abs(s - math.sin(2 * psi)) <= 4 * ULP


def test_pieces_give_the_time_lines_pointing_deep_into_a_mission():
    # 32.5123 Hz: pieces of 2**14 samples start at non-zero phases; periods 20 and 21 are ~2.3e6 samples in
    scan = PlanckScan(sample_rate=32.5123, mission_duration=2 * 86400.0, detectors=LFI30[:2])
    plan = ChunkPlan.from_scan(scan, MissionConfig(write_tod=False), NSIDE, lmax=24)
    rows, abq, omega, bounds = _pieces(scan, plan, range(20, 22), 8)
    steps_c, steps_s = scan._half.kernel_table
    assert rows[0, 1] == plan.first[20] and rows[-1, 2] == plan.first[22] and np.all(rows[1:, 1] == rows[:-1, 2])
    np.testing.assert_array_equal(omega, scan.spin_phase(rows[:, 1]))
    # eight lanes of equal samples, to one sample
    n = plan.first[22] - plan.first[20]
    shares = [int(np.sum(rows[a:b, 2] - rows[a:b, 1])) for a, b in zip(bounds[:-1], bounds[1:])]
    assert len(shares) == 8 and sum(shares) == n and max(shares) - min(shares) <= 1
    for (i, lo, hi, j0), ab in zip(rows, abq):
        assert 0 <= j0 < PIECE and i == (0 if lo < plan.first[21] else 1)
        j = j0 + np.arange(hi - lo)
        for d, det in enumerate(scan.detectors):
            q = [steps_c[j] * ab[d, 0, c] + steps_s[j] * ab[d, 1, c] for c in range(4)]
            # the time line's own arithmetic (HalfPhase.held_piece, then the compiled angles): the same bits
            np.testing.assert_array_equal(quaternion_angles(*q), scan.pointing(int(lo), int(hi), det))


@pytest.mark.parametrize("nside, chunk_periods", [(8, 3), (128, 2)])
def test_one_pass_bytes_is_what_a_chunk_allocates(nside, chunk_periods):
    # the memory check's "binning scratch" of a one-pass mission: measured by tracemalloc (numpy's and ducc0's
    # arrays; the kernels' few blocks of 256 samples are not seen) around one chunk, less the increment it
    # returns (the running state's, counted apart), within 15 %
    import tracemalloc

    from gsc_harmonic.pipeline.mission.one_pass import n_lanes, one_pass_bytes, one_pass_increment

    scan = PlanckScan(sample_rate=32.5123, mission_duration=4 * 3600.0, detectors=LFI30[:2])
    plan = ChunkPlan.from_scan(scan, MissionConfig(write_tod=False, chunk_periods=chunk_periods), nside,
                               polarized=True, lmax=64)
    n_phase = plan.circles.n_phase
    circ = np.random.default_rng(1).normal(size=(3, 2, chunk_periods, n_phase))
    lmax = np.array([64, 64, 32])
    one_pass_increment(plan, scan, circ, lmax, 0)  # compiled and warm
    tracemalloc.start()
    try:
        base = tracemalloc.get_traced_memory()[0]
        inc = one_pass_increment(plan, scan, circ, lmax, 0)
        peak = tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()
    returned = sum(a.nbytes for a in (inc.sums, inc.hits, inc.stats, inc.pol_ata, inc.pol_atd))
    predicted = one_pass_bytes(plan.npix, 2, 3, n_phase, chunk_periods, True)
    assert n_lanes(plan.npix, 2 * 4 + 5 + 6) == (8 if nside == 8 else 2)
    assert 0.85 <= (predicted + returned) / peak <= 1.15, (peak, predicted, returned)


def test_non_finite_pointing_is_refused_before_the_kernel(monkeypatch):
    # the compiled pass indexes the maps by pixel without bounds checks: a NaN quaternion must not reach it
    from gsc_harmonic.pipeline.mission.one_pass import one_pass_increment

    scan = PlanckScan(sample_rate=1.0123, spin_period=60.0, pointing_period=600.0, mission_duration=1200.0)
    plan = ChunkPlan.from_scan(scan, MissionConfig(write_tod=False, chunk_periods=2), NSIDE, lmax=8)
    good = PlanckScan.period_quaternions

    def broken(self, periods, detector):
        a, b = good(self, periods, detector)
        return np.full_like(a, np.nan), b

    monkeypatch.setattr(PlanckScan, "period_quaternions", broken)
    circ = np.zeros((1, len(scan.detectors), 2, plan.circles.n_phase))
    with pytest.raises(ValueError, match="non-finite pointing quaternions"):
        one_pass_increment(plan, scan, circ, np.array([8]), 0)
