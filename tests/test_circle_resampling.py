"""Resampled circles: a held axis whose sample phases do not repeat, against the brute-force time line.

The stated error (``gsc_harmonic.pipeline.mission.circle_resampling``): the resampled time line is
within 1e-4 of each region's peak |G| of the brute-force one (every sample interpolated by the
engine), at the engine's default accuracy epsilon = 1e-5; pixels, psi and hits are those of the brute
force exactly (they are computed sample by sample with its arithmetic).
"""
import h5py
import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.beams.analytic import (
    EllipticalGaussianPattern,
    PolarizedGaussianPattern,
    SchematicPattern,
)
from gsc_harmonic.beams.regions import split_regions
from gsc_harmonic.config import MissionConfig
from gsc_harmonic.config.scan_section import PLANCK_DETECTORS
from gsc_harmonic.convolve.harmonic import HarmonicEngine, HarmonicSettings
from gsc_harmonic.pipeline.mission import (
    ChunkPlan,
    mission_npoints,
    read_signal,
    stream_mission,
)
from gsc_harmonic.pipeline.mission.circle_resampling import (
    CIRCLE_EPSILON,
    CircleSpec,
    CircleResampler,
    circle_coefficients,
    circle_pointing,
    circle_spec,
    resample_circles,
)
from gsc_harmonic.scan.planck import Detector, PlanckScan
from gsc_harmonic.sky.base import Sky

NSIDE = 8
#: the stated error: |resampled - brute force| <= 1e-4 of the region's peak |G| (at engine epsilon 1e-5)
TARGET = 1e-4
# 32.51 Hz scaled down: 1.01 Hz, 60 s spin -> 60.6 samples per spin; 600 s periods (10 spins, 606 samples)
SCAN = PlanckScan(sample_rate=1.01, spin_period=60.0, pointing_period=600.0, mission_duration=4 * 600.0)
#: whole samples per spin (60) but periods of 10.5 spins: the spins do not align
UNALIGNED = PlanckScan(sample_rate=1.0, spin_period=60.0, pointing_period=630.0, mission_duration=4 * 630.0)
#: 60.738 samples per spin, 607.38 per period: the phases never repeat
IRREGULAR = PlanckScan(sample_rate=1.0123, spin_period=60.0, pointing_period=600.0, mission_duration=4 * 600.0)
LFI30 = tuple(Detector(d.name, np.radians(d.theta_b_deg), np.radians(d.phi_b_deg), np.radians(d.psi_pol_deg))
              for d in PLANCK_DETECTORS)
POL_SCAN = PlanckScan(sample_rate=1.01, spin_period=60.0, pointing_period=600.0, mission_duration=4 * 600.0,
                      detectors=LFI30)


def _random_alm(rng, lmax, ncomp):
    n = hp.Alm.getsize(lmax)
    ls, ms = hp.Alm.getlm(lmax, np.arange(n))
    alm = 1e-4 * (rng.normal(size=(ncomp, n)) + 1j * rng.normal(size=(ncomp, n))) / (1.0 + ls)
    alm[:, ms == 0] = alm[:, ms == 0].real
    alm[1:, ls < 2] = 0.0
    return alm


@pytest.fixture(scope="module")
def engine():
    """Intensity: elliptical main beam, schematic side lobes, two band limits, the default epsilon 1e-5."""
    alm = _random_alm(np.random.default_rng(3251), 24, 1)[0]
    pats = [EllipticalGaussianPattern(np.radians(3.0), 1.5, 0.3), SchematicPattern(), SchematicPattern()]
    regions = split_regions(pats, edges=np.radians([4.0, 20.0]), names=("main", "intermediate", "far"))
    settings = [HarmonicSettings(24, 6, 1e-5), HarmonicSettings(24, 8, 1e-5), HarmonicSettings(16, 8, 1e-5)]
    return HarmonicEngine(Sky(alm=alm, name="random"), regions, settings)


@pytest.fixture(scope="module")
def pol_engine():
    """Polarized sky (T, E, B) through a co-polar Gaussian cut in two polarized regions, epsilon 1e-5."""
    alm = _random_alm(np.random.default_rng(1950), 20, 3)
    regions = split_regions([PolarizedGaussianPattern(np.radians(4.0))] * 2, edges=np.radians([5.0]),
                            names=("main", "far"))
    return HarmonicEngine(Sky(alm=alm, name="random_pol"), regions,
                          [HarmonicSettings(20, 4, 1e-5), HarmonicSettings(12, 4, 1e-5)])


def _run(engine, path, scan, reuse, write=True):
    opts = MissionConfig(chunk_periods=2, ring_set_reuse=reuse, write_tod=write, write_pointing=write)
    return stream_mission(scan, engine, path, options=opts, nside=NSIDE, progress=False)


def _assert_maps_within_target(res, brute):
    """The same hits; each region's mean map within the target of its peak."""
    np.testing.assert_array_equal(res.hits, brute.hits)
    seen = brute.hits > 0
    for r in res.regions:
        scale = np.max(np.abs(brute.maps[r][seen]))
        np.testing.assert_allclose(res.maps[r][seen], brute.maps[r][seen], rtol=0, atol=TARGET * scale)


def _assert_within_target(path_a, path_b, scan, regions, target=TARGET):
    """Every detector's and region's time line of a within ``target`` of b's peak |G|; the worst ratio."""
    worst = 0.0
    for d in scan.detectors:
        for r in regions:
            a, b = read_signal(path_a, d.name, r), read_signal(path_b, d.name, r)
            err = np.max(np.abs(a - b)) / np.max(np.abs(b))
            assert err <= target, f"{d.name}/{r}: {err:.3g} of the peak"
            worst = max(worst, err)
    return worst


def _assert_same_pointing_and_hits(path_a, path_b, res_a, res_b, scan):
    """The same pixels, hits and pointing bits: where the phases repeat every few spins both sides copy
    each period's first repeat (PlanckScan.pointing), elsewhere both compute every sample alike."""
    with h5py.File(path_a, "r") as fa, h5py.File(path_b, "r") as fb:
        for d in scan.detectors:
            np.testing.assert_array_equal(fa[f"pointing/{d.name}/pixel"][()], fb[f"pointing/{d.name}/pixel"][()])
            for col in ("theta", "phi", "psi"):
                np.testing.assert_array_equal(fa[f"pointing/{d.name}/{col}"][()], fb[f"pointing/{d.name}/{col}"][()])
        np.testing.assert_array_equal(fa["state/hits"][()], fb["state/hits"][()])
    np.testing.assert_array_equal(res_a.hits, res_b.hits)


# ------------------------------------------------------------------ the band limit, on analytic circles
def _analytic_circles(rng, lmax):
    """g(w) -> (len(lmax), w.size): g_k = sum_{m <= lmax[k]} a_m cos(m w) + b_m sin(m w), random a, b."""
    coef = [rng.normal(size=(2, L + 1)) for L in lmax]

    def g(w):
        rows = []
        for L, (a, b) in zip(lmax, coef):
            m = np.arange(L + 1)
            rows.append(np.cos(np.outer(w, m)) @ a + np.sin(np.outer(w, m)) @ b)
        return np.stack(rows)

    return g


def test_band_limited_circle_is_reproduced_and_one_mode_less_is_not():
    # g = sum_{m <= L} a_m cos(m w) + b_m sin(m w) from 2L + 1 (or more) phases, read at arbitrary phases:
    # exact up to the nufft's epsilon (bound: epsilon * sum |c_m| <= 1e-6 sqrt(2L + 1) max|g| = 7e-6 max|g|
    # at L = 24; tolerance 1e-5).  Cutting the band at L - 1 loses the top mode: an order-one error.
    rng = np.random.default_rng(1)
    lmax = [24, 24, 11]
    g = _analytic_circles(rng, lmax)
    phases = rng.uniform(-3.0, 9.0, 2000)
    want = g(phases)
    for n in (2 * 24 + 1, circle_spec(24).n_phase, 3 * 24):
        got = resample_circles(g(2.0 * np.pi * np.arange(n) / n), lmax, phases)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-5 * np.max(np.abs(want)))
    n = circle_spec(24).n_phase
    short = resample_circles(g(2.0 * np.pi * np.arange(n) / n), [23, 23, 10], phases)
    assert np.max(np.abs(short - want)) > 1e-2 * np.max(np.abs(want))


def test_one_resampler_serves_every_shift():
    # CircleResampler on fixed phases w_j, read at w_j + shift for shifts of any size (a period's first
    # sample's phase): against the analytic circle at w_j + shift, within the same nufft bound as above
    # (1e-5 of the peak); a shift of the wrong sign (e^{-i m shift}) errs by order one
    lmax = [24, 11, 24]
    g = _analytic_circles(np.random.default_rng(5), lmax)
    n_grid = circle_spec(24).n_phase
    circles = g(2.0 * np.pi * np.arange(n_grid) / n_grid)
    phases = np.mod(2.0 * np.pi * np.arange(3000) / 97.3, 2.0 * np.pi)  # a time line's phases, 97.3 per spin
    resampler = CircleResampler(phases, 24)
    for shift, n in ((0.0, 3000), (1.234, 2999), (2.0 * np.pi - 1e-3, 1500), (41.7, 10)):
        want = g(phases[:n] + shift)
        got = resampler(circles, lmax, shift, n)
        assert got.shape == (3, n)
        np.testing.assert_allclose(got, want, rtol=0, atol=1e-5 * np.max(np.abs(want)))
        if shift:
            wrong = g(phases[:n] - shift)
            assert np.max(np.abs(got - wrong)) > 1e-2 * np.max(np.abs(want))
    with pytest.raises(ValueError, match="band limit of 24"):
        resampler(circles[1:2], [11])
    with pytest.raises(ValueError, match="outside"):
        resampler(circles, lmax, 0.0, 3001)
    with pytest.raises(ValueError, match="3 circles but 2 band limits"):
        resampler(circles, [24, 24])


def test_circle_spec_and_coefficients():
    spec = circle_spec(383)
    assert spec.n_phase == 768 and spec.lmax == 383 and spec.epsilon == CIRCLE_EPSILON
    assert '"n_phase": 768' in spec.attr()
    with pytest.raises(ValueError, match="n_phase"):
        CircleSpec(n_phase=40, lmax=20)  # below 2 lmax + 1
    # a single mode e^{3 i w} + its conjugate: c_3 = c_-3 = 1/2, in FFT order, zero beyond the band limit
    n = 16
    c = circle_coefficients(np.cos(3 * 2 * np.pi * np.arange(n) / n)[None], [5])
    want = np.zeros(11, complex)
    want[3] = want[-3] = 0.5
    np.testing.assert_allclose(c[0], want, rtol=0, atol=1e-15)
    with pytest.raises(ValueError, match="cannot hold"):
        circle_coefficients(np.zeros((1, 10)), [5])


def test_circle_pointing_is_the_time_lines_pointing_at_the_same_phases():
    # with 60 whole samples per spin, a circle of 60 phases is the time line's first spin of each period
    scan = PlanckScan(sample_rate=1.0, spin_period=60.0, pointing_period=600.0, mission_duration=3 * 600.0)
    d = scan.detectors[1]
    ring = circle_pointing(scan, [0, 1, 2], d, 60)
    for p in range(3):
        k0 = int(scan.period_first_sample(p))
        np.testing.assert_allclose(ring[p], scan.pointing(k0, k0 + 60, d), rtol=0, atol=1e-12)
    with pytest.raises(ValueError, match="stepped"):
        circle_pointing(PlanckScan(axis_motion="continuous", mission_duration=3600.0), [0], d, 8)


# ------------------------------------------------------------------ whole missions against the brute force
@pytest.mark.parametrize("scan, repeat", [(SCAN, 303), (UNALIGNED, None), (IRREGULAR, None)],
                         ids=["60.6-samples-per-spin", "10.5-spins-per-period", "607.38-samples-per-period"])
def test_resampled_circles_equal_the_brute_force_time_line(engine, tmp_path, scan, repeat):
    # 60.6 samples per spin: the phases repeat every 5 spins (303 samples), twice per period
    assert not scan.phases_repeat and scan.axis_motion == "stepped" and scan.repeat_samples == repeat
    brute = _run(engine, tmp_path / "brute.h5", scan, reuse=False)
    circ = _run(engine, tmp_path / "circles.h5", scan, reuse=True)
    n_phase = circle_spec(24).n_phase
    assert brute.layout == circ.layout == "timeline"
    assert circ.computed_samples == 2 * scan.n_periods * n_phase < brute.computed_samples == 2 * scan.n_samples
    with h5py.File(tmp_path / "circles.h5", "r") as f:
        assert f'"n_phase": {n_phase}' in f.attrs["circle_resampling"]
        assert f'"repeat_samples": {"null" if repeat is None else repeat}' in f.attrs["circle_resampling"]
    with h5py.File(tmp_path / "brute.h5", "r") as f:
        assert "circle_resampling" not in f.attrs
    # measured: 8e-6 of the peak at most (main), from the engine's own epsilon = 1e-5 carried along
    _assert_within_target(tmp_path / "circles.h5", tmp_path / "brute.h5", scan, circ.regions)
    _assert_same_pointing_and_hits(tmp_path / "circles.h5", tmp_path / "brute.h5", circ, brute, scan)
    _assert_maps_within_target(circ, brute)  # the same samples binned, values within the target
    # maps only: with repeating phases each period's first repeat alone is computed and binned, 2 times;
    # with phases that never repeat, the one-pass stage (tests/test_one_pass.py) reads the circles its own way
    compact = _run(engine, tmp_path / "compact.h5", scan, reuse=True, write=False)
    _assert_maps_within_target(compact, brute)
    if repeat is not None:
        np.testing.assert_allclose(compact.state.stats, circ.state.stats, rtol=1e-12, atol=0)
    else:
        peak = np.max(np.abs(circ.state.stats[..., :2]))
        np.testing.assert_allclose(compact.state.stats[..., :2], circ.state.stats[..., :2], rtol=0, atol=TARGET * peak)


def test_polarized_resampled_circles_equal_the_brute_force(pol_engine, tmp_path):
    # four radiometers, polarized sky and regions: d_r = integral (I T + Q_b Q + U_b U) per region
    brute = _run(pol_engine, tmp_path / "brute.h5", POL_SCAN, reuse=False)
    circ = _run(pol_engine, tmp_path / "circles.h5", POL_SCAN, reuse=True)
    assert circ.pol is not None and circ.computed_samples == 4 * 4 * circle_spec(20).n_phase
    _assert_within_target(tmp_path / "circles.h5", tmp_path / "brute.h5", POL_SCAN, circ.regions)
    _assert_same_pointing_and_hits(tmp_path / "circles.h5", tmp_path / "brute.h5", circ, brute, POL_SCAN)
    with h5py.File(tmp_path / "circles.h5", "r") as fa, h5py.File(tmp_path / "brute.h5", "r") as fb:
        # the normal matrices hold only pixels and psi: the brute force's, to the rounding of the sums (the
        # two repeats of each period are added before binning)
        np.testing.assert_allclose(fa["state/pol_ata"][()], fb["state/pol_ata"][()], rtol=1e-12, atol=1e-12)
    ok = brute.pol.solved
    compact = _run(pol_engine, tmp_path / "compact.h5", POL_SCAN, reuse=True, write=False)  # maps only
    for res in (circ, compact):
        np.testing.assert_array_equal(res.pol.solved, ok)
        np.testing.assert_array_equal(res.hits, brute.hits)
        for r in res.regions:
            # each sample within 1e-4 of the peak; the 3x3 solve amplifies by <= 1/sqrt(rcond) <= 32 (#20)
            scale = np.max(np.abs(brute.pol.maps[r][0, ok]))
            np.testing.assert_allclose(res.pol.maps[r][:, ok], brute.pol.maps[r][:, ok], rtol=0,
                                       atol=32 * TARGET * scale)
    np.testing.assert_allclose(compact.state.pol_ata, circ.state.pol_ata, rtol=1e-12, atol=1e-12)


def test_continuous_axis_and_repeating_phases_are_not_resampled(engine):
    cont = PlanckScan(sample_rate=1.01, spin_period=60.0, pointing_period=600.0, mission_duration=2 * 600.0,
                      axis_motion="continuous")
    plan = ChunkPlan.from_scan(cont, MissionConfig(), NSIDE, lmax=24)
    assert plan.circles is None and plan.layout == "timeline"  # no held circle: brute force
    assert mission_npoints(cont, True, lmax=24) == 2 * cont.n_samples
    rings = PlanckScan(sample_rate=1.0, spin_period=60.0, pointing_period=600.0, mission_duration=2 * 600.0)
    plan = ChunkPlan.from_scan(rings, MissionConfig(), NSIDE, lmax=24)
    assert plan.circles is None and plan.layout == "ring_set"
    # with ring sets one spin per period and detector (60 samples), not every sample (600 per period)
    assert mission_npoints(rings, True) == 2 * rings.n_periods * 60 and rings.n_samples == 2 * 600
    plan = ChunkPlan.from_scan(SCAN, MissionConfig(), NSIDE, lmax=24)
    n_phase = circle_spec(24).n_phase  # good_size(49) = 49
    assert plan.circles == circle_spec(24, repeat=303) and plan.layout == "timeline"
    assert plan.interpolated(0) == 2 * 4 * n_phase and plan.fold(0) == (4, 2, 303)  # one 24-period chunk
    assert not plan.compact and plan.weight == 1 and plan.per_detector(0) == 4 * 606
    plan = ChunkPlan.from_scan(SCAN, MissionConfig(write_tod=False), NSIDE, lmax=24)  # maps only: compact
    assert plan.compact and plan.weight == 2 and plan.fold(0) is None and plan.per_detector(0) == 4 * 303
    assert mission_npoints(SCAN, True, lmax=24) == 2 * 4 * n_phase
    # N = good_size(2 lmax + 1), which is more than 2 lmax + 1 at lmax = 383 (767 = 13 x 59 -> 768)
    assert mission_npoints(SCAN, True, lmax=383) == 2 * 4 * circle_spec(383).n_phase == 2 * 4 * 768
    assert mission_npoints(SCAN, True) == mission_npoints(SCAN, False) == 2 * SCAN.n_samples  # without lmax
    assert ChunkPlan.from_scan(SCAN, MissionConfig(ring_set_reuse=False), NSIDE, lmax=24).circles is None


def test_lowest_band_limits_keep_their_negative_modes():
    # lmax 1 and 0 (a pair of lmax 1, a lone constant): g = a_0 + a_1 cos w + b_1 sin w needs c_{-1} as
    # well as c_1, else half of the m = 1 term is lost; a constant needs only c_0.  Exact up to the nufft
    # (bound epsilon sqrt(2 L + 1) max|g| = 1.7e-6 max|g|; tolerance 1e-5)
    lmax = [1, 1, 0]
    g = _analytic_circles(np.random.default_rng(11), lmax)
    phases = np.random.default_rng(12).uniform(-3.0, 9.0, 500)
    want = g(phases)
    n = circle_spec(1).n_phase
    assert n == 3 and circle_spec(0).n_phase == 1
    got = resample_circles(g(2.0 * np.pi * np.arange(n) / n), lmax, phases)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-5 * np.max(np.abs(want)))
    const = resample_circles(np.full((1, 1), 2.5), [0], phases)  # one phase holds a constant
    np.testing.assert_allclose(const, 2.5, rtol=0, atol=1e-5 * 2.5)


def test_circle_spec_validation_bounds():
    # the stated domains: lmax >= 0, n_phase >= 2 lmax + 1, epsilon in (2e-13, 0.1], repeat None or >= 1
    for ok in (dict(n_phase=1, lmax=0), dict(n_phase=49, lmax=24), dict(n_phase=49, lmax=24, epsilon=0.1),
               dict(n_phase=49, lmax=24, epsilon=3e-13), dict(n_phase=49, lmax=24, repeat=1)):
        CircleSpec(**ok)
    for bad, field in ((dict(n_phase=48, lmax=24), "n_phase"), (dict(n_phase=1, lmax=-1), "lmax"),
                       (dict(n_phase=49, lmax=24, epsilon=np.nextafter(0.1, 1.0)), "epsilon"),
                       (dict(n_phase=49, lmax=24, epsilon=2e-13), "epsilon"),
                       (dict(n_phase=49, lmax=24, repeat=0), "repeat")):
        with pytest.raises(ValueError, match=f"CircleSpec.{field}"):
            CircleSpec(**bad)


def test_maps_only_with_pointing_written_is_not_compact(engine, tmp_path):
    # a compact plan computes only each period's first repeat: with the pointing written (and no TOD) every
    # sample's pointing must be there, the brute force's bits (PlanckScan.pointing), and all samples binned
    res = stream_mission(SCAN, engine, tmp_path / "m.h5", nside=NSIDE, progress=False,
                         options=MissionConfig(chunk_periods=2, ring_set_reuse=True, write_tod=False,
                                               write_pointing=True))
    with h5py.File(tmp_path / "m.h5", "r") as f:
        assert "signal" not in f
        for d in SCAN.detectors:
            ptg = SCAN.pointing(0, SCAN.n_samples, d)
            np.testing.assert_array_equal(f[f"pointing/{d.name}/pixel"][()],
                                          hp.ang2pix(NSIDE, ptg[:, 0], ptg[:, 1]))
            for i, col in enumerate(("theta", "phi", "psi")):
                np.testing.assert_array_equal(f[f"pointing/{d.name}/{col}"][()], ptg[:, i])
    assert int(res.hits.sum()) == 2 * SCAN.n_samples
