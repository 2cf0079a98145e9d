"""Planck-like scan: fast quaternion pointings against the frame construction shared with scan.paper (scan.frames)."""
from fractions import Fraction

import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.conventions import ecliptic_to_galactic_matrix, euler_to_frames, frames_to_euler
from gsc_harmonic.scan.paper import ScanGeometry
from gsc_harmonic.scan.planck import DEFAULT_DETECTORS, MAX_REPEAT_SAMPLES, SUN_RATE, Detector, PlanckScan
from gsc_harmonic.scan.quaternions import pointing_to_quaternion, quaternion_to_pointing
from gsc_harmonic.units import JULIAN_YEAR_S

TOL = 1e-9  # rad: the agreement target of docs/conventions.md #15 (round-off is ~1e-14)


def _angle_diff(a, b):
    """|a - b| for (theta, phi, psi) with phi and psi compared modulo 2 pi."""
    d = np.asarray(a) - np.asarray(b)
    d[..., 1:] = (d[..., 1:] + np.pi) % (2 * np.pi) - np.pi
    return np.abs(d)


def _small(**kw):
    base = dict(sample_rate=1.0, spin_period=60.0, pointing_period=600.0, mission_duration=6 * 600.0)
    base.update(kw)
    return PlanckScan(**base)


def _quat_matrix(q):
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


def test_quaternion_is_the_ducc0_rotation(rng):
    n = 2000
    ptg = np.stack([np.arccos(rng.uniform(-1, 1, n)), rng.uniform(0, 2 * np.pi, n), rng.uniform(-np.pi, np.pi, n)], -1)
    q = pointing_to_quaternion(ptg)
    np.testing.assert_allclose(np.linalg.norm(q, axis=-1), 1.0, atol=1e-15)
    # standard (Hamilton, q v q*) rotation matrix of q has the beam axes as columns (conventions.py)
    np.testing.assert_allclose(np.swapaxes(_quat_matrix(q), -1, -2), euler_to_frames(*ptg.T), atol=1e-14)
    for sign in (1.0, -1.0):  # q and -q are the same rotation
        back = quaternion_to_pointing(*(sign * q.T))
        assert np.all(_angle_diff(back, ptg) < 1e-13)
        assert np.all((back[:, 0] >= 0) & (back[:, 0] <= np.pi))
        assert np.all((back[:, 1] >= 0) & (back[:, 1] <= 2 * np.pi))
        assert np.all((back[:, 2] >= -np.pi) & (back[:, 2] < np.pi))


@pytest.mark.parametrize("det", DEFAULT_DETECTORS, ids=lambda d: d.name)
def test_rings_equal_scan_geometry(det):
    # one spin per period = one ScanGeometry ring when the axis steps by 2 pi / n_s per period
    ns, tp = 12, 600.0
    lam0 = np.radians(17.0)
    scan = _small(pointing_period=tp, mission_duration=ns * tp, spin_axis_rate=2 * np.pi / (ns * tp), lambda0=lam0,
                  detectors=(det,))
    geom = ScanGeometry(alpha=scan.alpha, theta_b=det.theta_b, phi_b=det.phi_b, n_spin=ns, n_samples=60,
                        lambda0=lam0, mission_duration=ns * tp)
    ref = frames_to_euler(geom.beam_frames(coord="G"))
    rings = scan.ring_pointing(np.arange(ns), det)
    assert np.max(_angle_diff(rings, ref)) < TOL
    # the full time line repeats that circle on every spin of the period
    line = scan.pointing(0, scan.n_samples, det).reshape(ns, 10, 60, 3)
    assert np.max(_angle_diff(line, ref[:, None])) < TOL


def test_fixed_spin_axis_equals_one_scan_geometry_ring():
    # the same alpha, theta_B, phi_B and a fixed spin axis, built both ways
    det = DEFAULT_DETECTORS[0]
    lam0 = np.radians(123.0)
    scan = _small(spin_axis_rate=0.0, lambda0=lam0, detectors=(det,))
    geom = ScanGeometry(alpha=scan.alpha, theta_b=det.theta_b, phi_b=det.phi_b, n_spin=1, n_samples=60,
                        lambda0=lam0)
    ref = frames_to_euler(geom.beam_frames(coord="G"))[0]
    line = scan.pointing(0, scan.n_samples, det).reshape(-1, 60, 3)  # 60 spins of 60 samples
    assert np.max(_angle_diff(line, ref[None])) < TOL


@pytest.mark.parametrize("det", DEFAULT_DETECTORS, ids=lambda d: d.name)
def test_samplers_give_the_same_frames_where_geometries_coincide(det):
    # one spin per period with the axis stepping 2 pi / n_s: period p, sample j of PlanckScan is
    # ring p, sample j of ScanGeometry (the same frames up to the round-off of lambda and omega)
    ns, tp, lam0 = 12, 60.0, np.radians(17.0)
    scan = PlanckScan(sample_rate=1.0, spin_period=60.0, pointing_period=tp, mission_duration=ns * tp,
                      spin_axis_rate=2 * np.pi / (ns * tp), lambda0=lam0, detectors=(det,))
    geom = ScanGeometry(alpha=scan.alpha, theta_b=det.theta_b, phi_b=det.phi_b, n_spin=ns, n_samples=60,
                        lambda0=lam0, mission_duration=ns * tp)
    k = np.arange(scan.n_samples)
    for coord in ("E", "G"):
        ref = geom.beam_frames(coord=coord).reshape(-1, 3, 3)
        np.testing.assert_allclose(scan.beam_frames(k, det, coord), ref, rtol=0, atol=1e-13)
    np.testing.assert_allclose(scan.period_spin_axes(np.arange(ns)), geom.spin_axes()[:, 0], rtol=0, atol=1e-14)
    # both samplers go through the one construction of scan.frames: same axis and phase, same bits
    s, om = geom.spin_axes()[:, :1], np.zeros(1)
    np.testing.assert_array_equal(scan.beam_frames_ecliptic(s, om, Detector("c", det.theta_b, det.phi_b)),
                                  geom.beam_frames(coord="E")[:, :1])


def test_fixed_axis_time_line_equals_frames():
    # fixed spin axis (rate 0), non-integer samples per spin: every sample against the frame path
    det = Detector("x", np.radians(3.0), np.radians(40.0), psi_pol=np.radians(22.5))
    scan = _small(sample_rate=1.37, spin_axis_rate=0.0, lambda0=np.radians(250.0), detectors=(det,))
    assert scan.samples_per_spin is None and not scan.phases_repeat
    fast = scan.pointing(0, scan.n_samples, det)
    slow = frames_to_euler(scan.beam_frames(np.arange(scan.n_samples), det))
    assert np.max(_angle_diff(fast, slow)) < TOL
    # and the frame path is ScanGeometry's ring with the same phases: sample k at omega = 2 pi k / 82.2
    k = np.arange(0, scan.n_samples, 7)
    geom_frames = ScanGeometry(alpha=scan.alpha, theta_b=det.theta_b, phi_b=det.phi_b, n_spin=1, n_samples=1,
                               lambda0=scan.lambda0).beam_frames(coord="G")[0, 0]
    assert geom_frames.shape == (3, 3)
    first = frames_to_euler(geom_frames)
    psi_no_pol = first[2]
    assert _angle_diff(fast[0], [first[0], first[1], psi_no_pol + det.psi_pol]).max() < TOL
    # omega(k) = 2 pi k / (f_s T_spin) mod 2 pi, the phase of sample k
    d = scan.spin_phase(k) - 2 * np.pi * k / (1.37 * 60.0)
    assert np.all(np.abs((d + np.pi) % (2 * np.pi) - np.pi) < 1e-12)


def test_polarisation_angle_adds_to_psi():
    a = Detector("a", np.radians(5.62), np.radians(126.03), 0.0)
    b = Detector("b", np.radians(5.62), np.radians(126.03), np.radians(30.0))
    scan = _small(detectors=(a, b))
    pa, pb = scan.pointing(0, 1200, a), scan.pointing(0, 1200, b)
    d = _angle_diff(pb, pa + np.array([0.0, 0.0, np.radians(30.0)]))
    assert d.max() < 1e-12


def test_continuous_precession_equals_scan_geometry():
    # continuous axis motion with precession = ScanGeometry's (continuous) precession on one ring
    beta, period = np.radians(7.5), 3000.0
    det = DEFAULT_DETECTORS[0]
    scan = _small(beta=beta, precession_period=period, axis_motion="continuous", spin_axis_rate=0.0,
                  lambda0=np.radians(40.0), detectors=(det,))
    assert not scan.phases_repeat
    geom = ScanGeometry(alpha=scan.alpha, theta_b=det.theta_b, phi_b=det.phi_b, n_spin=1, n_samples=60,
                        lambda0=np.radians(40.0), beta=beta, precession_period=period, spin_period=60.0)
    ref = frames_to_euler(geom.beam_frames(coord="G"))[0]
    assert np.max(_angle_diff(scan.pointing(0, 60, det), ref)) < TOL


def test_continuous_axis_between_knots_equals_frames():
    # a continuously moving axis: (A, B) exact at knots, linear in between; against the 3x3 frame
    # path at every 7th sample, with the cycloid and the Sun's motion both 100x faster than Planck's
    scan = PlanckScan(sample_rate=32.5, mission_duration=6 * 3600.0, axis_motion="continuous",
                      beta=np.radians(7.5), precession_period=0.005 * 365.25 * 86400, spin_axis_rate=100 * SUN_RATE)
    det = scan.detectors[1]
    assert 4 / scan.sample_rate < scan.knot_spacing < scan.spin_period  # the knot path, knots below a spin
    n = scan.n_samples
    fast = scan.pointing(0, n, det, nthreads=2)
    k = np.arange(0, n, 7)
    assert np.max(_angle_diff(fast[k], frames_to_euler(scan.beam_frames(k, det)))) < 1e-10  # (omega dt)^2 / 16
    # chunk boundaries (inside knot segments) and threads do not change a bit
    pieces = np.concatenate([scan.pointing(a, min(a + 100_003, n), det) for a in range(0, n, 100_003)])
    assert np.array_equal(fast, pieces)
    # the default continuous scan knots once per spin
    assert PlanckScan(axis_motion="continuous").knot_spacing == 60.0


def test_stepped_cycloid_holds_axis_per_period():
    scan = _small(beta=np.radians(7.5), precession_period=2400.0)
    det = scan.detectors[0]
    assert scan.phases_repeat
    axes = scan.period_spin_axes(np.arange(scan.n_periods))
    t = np.arange(scan.n_periods) * scan.pointing_period
    np.testing.assert_allclose(axes, scan.spin_axis_at(t), atol=0)
    # opening angle to the anti-Sun direction is beta
    lam = scan.lambda0 + scan.spin_axis_rate * t
    f = np.stack([np.cos(lam), np.sin(lam), 0 * lam], -1)
    np.testing.assert_allclose(np.sum(axes * f, -1), np.cos(np.radians(7.5)), atol=1e-14)
    # the reference frames of a period use that period's axis: line of sight at alpha from it
    m = ecliptic_to_galactic_matrix()
    k = scan.period_first_sample(np.arange(scan.n_periods)) + 13
    frames = scan.beam_frames(k, Detector("on_axis", 0.0, 0.0))
    np.testing.assert_allclose(np.sum(frames[:, 2] * (axes @ m.T), -1), np.cos(scan.alpha), atol=1e-14)
    line = scan.pointing(0, scan.n_samples, det).reshape(scan.n_periods, 10, 60, 3)
    rings = scan.ring_pointing(np.arange(scan.n_periods), det)
    assert np.array_equal(line, np.broadcast_to(rings[:, None], line.shape))  # bit for bit


def test_default_time_line_and_sun_following_step():
    scan = PlanckScan()
    assert scan.samples_per_spin == 1950 and scan.spins_per_period == 60 and scan.phases_repeat
    assert scan.n_periods == 8766 and scan.n_samples == 8766 * 117000  # 1.0257e9 per detector-year
    axes = scan.period_spin_axes(np.arange(3))
    step = np.degrees(np.arccos(np.clip(np.sum(axes[0] * axes[1]), -1, 1))) * 60.0
    assert step == pytest.approx(360.0 * 60.0 / (365.25 * 24.0), rel=1e-9)  # 2.4641 arcmin per hour
    assert SUN_RATE * JULIAN_YEAR_S == pytest.approx(2 * np.pi, rel=1e-15)
    assert JULIAN_YEAR_S == 365.25 * 86400.0
    # the line of sight is at 85 deg from the spin axis; the beam at theta_B from the line of sight
    k = np.arange(0, 1950, 50)
    on_axis = scan.beam_frames(k, Detector("los", 0.0, 0.0), coord="E")[:, 2]
    np.testing.assert_allclose(on_axis @ axes[0], np.cos(np.radians(85.0)), atol=1e-14)
    beam = scan.beam_frames(k, scan.detectors[0], coord="E")[:, 2]
    np.testing.assert_allclose(np.sum(beam * on_axis, -1), np.cos(np.radians(5.62)), atol=1e-14)


def test_mirror_detector_is_the_reflection_in_the_symmetry_plane():
    scan = _small()
    a, b = scan.detectors
    k = np.arange(0, 600, 11)
    za = scan.beam_frames(k, a, coord="E")[:, 2]
    zb = scan.beam_frames(k, b, coord="E")[:, 2]
    s = scan.spin_axis_at(np.zeros(1))[0]
    p = scan.beam_frames(k, Detector("los", 0.0, 0.0), coord="E")[:, 2]
    n = np.cross(s, p)
    n /= np.linalg.norm(n, axis=-1, keepdims=True)
    np.testing.assert_allclose(zb, za - 2 * np.sum(za * n, -1, keepdims=True) * n, atol=1e-14)


def test_periods_partition_the_samples():
    scan = _small(sample_rate=1.7, pointing_period=100.5, mission_duration=1000.0)  # 170.85 samples per period
    first = scan.period_first_sample(np.arange(scan.n_periods + 1))
    assert scan.n_periods == 10 and first[0] == 0 and scan.n_samples == first[-1] == 1709
    t = scan.times(np.arange(scan.n_samples))
    p = scan.period_of_sample(np.arange(scan.n_samples))
    assert np.all(t >= p * scan.pointing_period - 1e-9) and np.all(t < (p + 1) * scan.pointing_period)
    assert np.all(np.diff(first) >= 170)


@pytest.mark.parametrize("rate", [32.5123, 76.8323])
def test_period_boundaries_follow_the_documented_rule(rate):
    # the first sample of period p is the smallest k >= p f_s T_p - 1e-6 (docs/conventions.md, "Time
    # line"), here in exact arithmetic on the binary f_s and T_p (Fraction) over a year of hourly
    # periods.  Every p whose decimal p f_s T_p is whole lies within 1e-9 of a whole number in binary,
    # on either side; the rule starts the period there, where a plain ceil of the floating-point
    # product would put it one sample late (32.5123 Hz, p = 25: 2926107.0000000005).  No p lies near the
    # rule's own threshold (1e-6 of a sample), so round-off cannot decide the test
    scan = _small(sample_rate=rate, pointing_period=3600.0, mission_duration=365.25 * 86400.0)
    assert scan.samples_per_period is None  # not whole: the floating-point path
    spp = Fraction(rate) * Fraction(3600.0)
    tol = Fraction(1, 10**6)
    p = np.arange(scan.n_periods + 1)
    exact = np.array([-((tol - int(q) * spp).__floor__()) for q in p], dtype=np.int64)  # ceil(p spp - tol)
    gaps = [abs((int(q) * spp - tol) - round(int(q) * spp - tol)) for q in p]
    assert min(gaps) > Fraction(1, 10**8)
    assert np.any(np.ceil(p * (rate * 3600.0)) != exact)  # the case the rule is for occurs
    np.testing.assert_array_equal(scan.period_first_sample(p), exact)


def test_threads_and_chunk_boundaries_do_not_change_pointing():
    scan = _small(sample_rate=5.0)
    det = scan.detectors[1]
    whole = scan.pointing(0, scan.n_samples, det)
    threaded = scan.pointing(0, scan.n_samples, det, nthreads=2)
    pieces = np.concatenate([scan.pointing(a, min(a + 1234, scan.n_samples), det)
                             for a in range(0, scan.n_samples, 1234)])
    assert np.array_equal(whole, threaded) and np.array_equal(whole, pieces)


@pytest.mark.parametrize("motion", ["stepped", "continuous"])
def test_pointing_and_pixels_on_two_threads_equal_the_serial_ones_and_healpy(motion):
    # 5.3 Hz, phases that never repeat: every sample computed, in 4+ pieces of 2**14, shared out to two
    # threads with nthreads=2 (phase_pieces.run_ranges); the same bits as on one thread, and the
    # pixels are healpy's.  k0 starts inside a piece, k1 ends inside one.
    scan = _small(sample_rate=5.3123, mission_duration=6 * 3600.0, pointing_period=3600.0, axis_motion=motion)
    det = scan.detectors[0]
    assert not scan.phases_repeat and scan.repeat_samples is None
    k0, k1 = 777, 777 + 4 * 2**14 + 1001
    got = {}
    for nt in (1, 2):
        ptg, pix = np.empty((k1 - k0, 3)), np.empty(k1 - k0, dtype=np.int64)
        scan.pointing(k0, k1, det, nthreads=nt, out=ptg, pixel_nside=16, pixel_out=pix)
        got[nt] = ptg, pix
    assert np.array_equal(got[1][0], got[2][0]) and np.array_equal(got[1][1], got[2][1])
    assert np.array_equal(got[2][1], hp.ang2pix(16, got[2][0][:, 0], got[2][0][:, 1]))
    assert np.array_equal(got[2][0], scan.pointing(k0, k1, det))  # and without pixels


def test_circle_copied_to_each_spin_equals_every_sample_computed(monkeypatch):
    # phases repeat (300 samples per spin, 10 spins per period): pointing() computes each
    # period's circle once and copies it; forcing the per-sample path must give the same bits
    scan = _small(sample_rate=5.0)
    det = scan.detectors[0]
    assert scan.phases_repeat
    k0, k1 = 1234, scan.n_samples - 77  # starts and ends inside a spin, spans period boundaries
    n = k1 - k0
    copied, pix_copied = np.empty((n, 3)), np.empty(n, dtype=np.int64)
    scan.pointing(k0, k1, det, nthreads=2, out=copied, pixel_nside=16, pixel_out=pix_copied)
    monkeypatch.setattr(PlanckScan, "phases_repeat", property(lambda self: False))
    every, pix_every = np.empty((n, 3)), np.empty(n, dtype=np.int64)
    scan.pointing(k0, k1, det, nthreads=2, out=every, pixel_nside=16, pixel_out=pix_every)
    assert np.array_equal(copied, every) and np.array_equal(pix_copied, pix_every)
    # the ranges HarmonicEngine.convolve_pointing(check=False) relies on
    assert copied[:, 0].min() >= 0 and copied[:, 0].max() <= np.pi
    assert copied[:, 1].min() >= 0 and copied[:, 1].max() <= 2 * np.pi
    assert np.all(np.abs(copied[:, 2]) <= np.pi)


def test_ring_pointing_is_the_time_line_circle_bit_for_bit():
    # 300 samples per spin, 10 spins per 600 s period, 120 periods: ring_pointing computes blocks of
    # 2**14 // 300 = 54 periods at once (54 + 54 + 12); each row must be every spin of its period
    scan = _small(sample_rate=5.0, mission_duration=120 * 600.0)
    det = scan.detectors[1]
    rings = scan.ring_pointing(np.arange(scan.n_periods), det)
    line = scan.pointing(0, scan.n_samples, det).reshape(scan.n_periods, 10, 300, 3)
    assert rings.shape == (120, 300, 3)
    for spin in (0, 9):
        assert np.array_equal(rings, line[:, spin])
    assert np.array_equal(scan.ring_pointing([119, 3], det), rings[[119, 3]])


def test_phases_repeating_every_few_spins_are_copied():
    # 1.37 Hz and 60 s spins: 82.2 samples per spin, whole again after q = 5 spins (m = 411), and
    # 822 samples per 600 s period = 2 repeats: pointing() computes each period's first 411 samples
    # and copies them; forcing the per-sample path must agree to round-off (the copy's phase, that
    # of the sample one repeat earlier, and the sample's own differ by the round-off of
    # PlanckScan.spin_phase and of the piece's angle addition), and both must agree with the 3x3
    # frame path to the target
    det = Detector("x", np.radians(3.0), np.radians(40.0), psi_pol=np.radians(22.5))
    scan = _small(sample_rate=1.37, detectors=(det,))
    assert not scan.phases_repeat and scan.repeat_samples == 411
    assert PlanckScan(sample_rate=32.51).repeat_samples == 9753  # 1950.6 per spin: q = 5, 12 per hour
    assert PlanckScan(sample_rate=32.5123).repeat_samples is None
    # whole after q = 541 spins (m = 541 * 1950 + 1 = 1054951 > 2**20) in 18 h periods: too long to copy,
    # so every sample is computed (and binned) as where the phases never repeat
    nu = 1950.0 + 1.0 / 541.0
    long_repeat = PlanckScan(sample_rate=nu / 60.0, pointing_period=2 * 541 * 60.0, mission_duration=2 * 541 * 120.0)
    assert long_repeat.samples_per_period == 2 * 1054951 > 2 * MAX_REPEAT_SAMPLES
    assert long_repeat.repeat_samples is None
    k0, k1 = 100, scan.n_samples - 33  # starts and ends inside a repeat, spans period boundaries
    n = k1 - k0
    copied, pix_copied = np.empty((n, 3)), np.empty(n, dtype=np.int64)
    scan.pointing(k0, k1, det, nthreads=2, out=copied, pixel_nside=16, pixel_out=pix_copied)
    slow = frames_to_euler(scan.beam_frames(np.arange(k0, k1), det))
    assert np.max(_angle_diff(copied, slow)) < TOL
    every_scan = _small(sample_rate=1.37, detectors=(det,))
    every_scan.__dict__["repeat_samples"] = None  # the cached property, forced off: every sample computed
    every, pix_every = np.empty((n, 3)), np.empty(n, dtype=np.int64)
    every_scan.pointing(k0, k1, det, out=every, pixel_nside=16, pixel_out=pix_every)
    assert np.max(_angle_diff(copied, every)) < 1e-13
    assert np.array_equal(pix_copied, pix_every)


def test_rotated_half_phase_keeps_the_target_late_in_a_mission():
    # non-repeating phases (1950.3995 samples per spin): each piece of 2**14 samples rotates its
    # first sample's half-phase by a cached table instead of a sine and cosine per sample; four
    # years in, against the 3x3 frame path (its own phase per sample), and the pieces are a fixed
    # grid: any split of the range gives the same bits
    scan = PlanckScan(sample_rate=32.50666, mission_duration=4 * JULIAN_YEAR_S)
    det = scan.detectors[0]
    assert scan.repeat_samples is None and not scan.phases_repeat
    k0 = scan.n_samples - 50_000
    fast = scan.pointing(k0, scan.n_samples, det, nthreads=2)
    k = np.arange(k0, scan.n_samples, 13)
    assert np.max(_angle_diff(fast[k - k0], frames_to_euler(scan.beam_frames(k, det)))) < TOL
    split = np.concatenate([scan.pointing(a, min(a + 7_777, scan.n_samples), det)
                            for a in range(k0, scan.n_samples, 7_777)])
    assert np.array_equal(fast, split)
    # the phase itself, against exact rational arithmetic on the same f_s T_spin: ~1e-16 of a
    # spin (mod(k / nu, 1) in floating point errs by 2.9e-9 rad here)
    nu = Fraction(scan.samples_per_spin_float)
    exact = np.array([float(2 * Fraction(int(j)) / nu % 2) for j in k[::97]]) * np.pi
    d = scan.spin_phase(k[::97]) - exact
    assert np.max(np.abs((d + np.pi) % (2 * np.pi) - np.pi)) < 1e-12


def test_pixels_of_beam_centres():
    scan = _small()
    det = scan.detectors[0]
    k = np.arange(0, 3600, 3)
    ptg = scan.pointing(0, 3600, det)[k]
    z = scan.beam_frames(k, det)[:, 2]
    assert np.array_equal(hp.ang2pix(64, ptg[:, 0], ptg[:, 1]), hp.vec2pix(64, *z.T))


@pytest.mark.parametrize("kw, fragment", [
    (dict(alpha=0.0), "alpha"), (dict(sample_rate=-1.0), "sample_rate"), (dict(axis_motion="wobbly"), "axis_motion"),
    (dict(detectors=()), "detectors"), (dict(beta=np.radians(95.0)), "beta"),
    (dict(detectors=(DEFAULT_DETECTORS[0], DEFAULT_DETECTORS[0])), "unique"),
    (dict(sample_rate=1e-4, pointing_period=10.0), "at least one sample"),
])
def test_invalid_scan(kw, fragment):
    with pytest.raises(ValueError, match=fragment):
        _small(**kw)


def test_ring_pointing_refused_when_phases_do_not_repeat():
    with pytest.raises(ValueError, match="do not repeat"):
        _small(sample_rate=1.37).ring_pointing([0], DEFAULT_DETECTORS[0])
    with pytest.raises(ValueError, match="theta_b"):
        Detector("x", np.radians(95.0), 0.0)


def test_continuous_axis_through_a_psi_wrap_equals_frames():
    # near lambda = 177.15 deg the psi of the omega = 0 beam frame passes +-pi, so the quaternion A of two
    # neighbouring knots (60 s apart here) changes sign: the interpolation must align their signs first
    det = DEFAULT_DETECTORS[0]
    scan = PlanckScan(axis_motion="continuous", lambda0=np.radians(177.150618509198), mission_duration=3600.0)
    assert scan.knot_spacing == 60.0
    knots = frames_to_euler(scan.beam_frames(np.array([1950, 3900]), Detector("d0", det.theta_b, det.phi_b)))
    assert abs(knots[1, 2] - knots[0, 2]) > 6.0  # the premise: psi at omega = 0 jumps by ~2 pi between knots 1, 2
    n = int(300 * 32.5)
    fast = scan.pointing(0, n, det)
    slow = frames_to_euler(scan.beam_frames(np.arange(n), det))
    assert np.max(_angle_diff(fast, slow)) < TOL


def test_continuous_axis_with_non_whole_samples_per_spin_equals_frames():
    # 5.3123 Hz and 60 s spins (318.738 samples per spin): the half-phases come piece by piece by angle
    # addition (no table), under A(t), B(t) interpolated between knots; every 5th sample against the 3x3 path
    scan = _small(sample_rate=5.3123, mission_duration=2 * 3600.0, pointing_period=3600.0, axis_motion="continuous",
                  spin_axis_rate=30 * SUN_RATE)
    det = Detector("x", np.radians(3.0), np.radians(40.0), psi_pol=np.radians(22.5))
    assert scan.samples_per_spin is None and scan.knot_spacing * scan.sample_rate > 4
    k0, k1 = 777, 777 + 2 * 2**14 + 1001
    fast = scan.pointing(k0, k1, det)
    k = np.arange(k0, k1, 5)
    assert np.max(_angle_diff(fast[k - k0], frames_to_euler(scan.beam_frames(k, det)))) < TOL


def test_dense_knots_compute_every_frame_exactly():
    # an axis so fast that knots would be under 4 samples apart (1 Hz, knots 0.63 s): every frame is
    # computed by the 3x3 construction (docs/conventions.md, "Fast pointing"), the same bits as beam_frames
    scan = _small(axis_motion="continuous", spin_axis_rate=100 * SUN_RATE)
    det = scan.detectors[0]
    assert scan.knot_spacing * scan.sample_rate < 4.0
    k0, k1 = 100, 700
    assert np.array_equal(scan.pointing(k0, k1, det), frames_to_euler(scan.beam_frames(np.arange(k0, k1), det)))


def test_repeat_must_divide_a_period_at_least_twice():
    # 1950.6 samples per spin (32.51 Hz) repeat after q = 5 spins (9753 samples): a 300 s period (9753 samples)
    # holds the repeat once, which is no repeat to copy (docs: "dividing the period's samples at least twice")
    assert PlanckScan(sample_rate=32.51, pointing_period=300.0).samples_per_period == 9753
    assert PlanckScan(sample_rate=32.51, pointing_period=300.0).repeat_samples is None
    assert PlanckScan(sample_rate=32.51, pointing_period=600.0).repeat_samples == 9753


def test_boundaries_of_detector_and_period():
    # theta_B in [0, 90): 90 deg is refused; a period of exactly one sample is allowed
    with pytest.raises(ValueError, match="theta_b"):
        Detector("x", 0.5 * np.pi, 0.0)
    Detector("x", 0.0, 0.0)
    scan = _small(sample_rate=1.0, pointing_period=1.0, mission_duration=10.0)
    assert scan.samples_per_period == 1 and scan.n_periods == 10 and scan.n_samples == 10
    assert np.array_equal(scan.period_of_sample(np.arange(10)), np.arange(10))
