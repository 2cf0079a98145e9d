"""Scan geometry against the definitions of docs/conventions.md #2-#5 (each checked from its own formula)."""
import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.config import load_config
from gsc_harmonic.conventions import frames_to_euler
from gsc_harmonic.scan import frames
from gsc_harmonic.scan.from_config import scan_from_config
from gsc_harmonic.scan.paper import ScanGeometry
from gsc_harmonic.units import JULIAN_YEAR_S


def _geom(**kw):
    base = dict(alpha=np.radians(80.0), theta_b=np.radians(5.62), phi_b=np.radians(126.03), n_spin=12, n_samples=36)
    base.update(kw)
    return ScanGeometry(**base)


def test_spin_axis_anti_sun_in_ecliptic():
    g = _geom(lambda0=np.radians(10.0))
    s = g.spin_axes()[:, 0, :]
    lam = np.radians(10.0) + 2 * np.pi * np.arange(12) / 12
    np.testing.assert_allclose(s, np.stack([np.cos(lam), np.sin(lam), 0 * lam], -1), atol=1e-15)


def test_line_of_sight_opening_angle_start_and_sense():
    g = _geom()
    tel = g.telescope_frames()
    p, s = tel[..., 2, :], g.spin_axes()
    np.testing.assert_allclose(np.sum(p * s, -1), np.cos(g.alpha), atol=1e-14)
    # omega = 0 is the point of the circle closest to ecliptic north: largest z on each ring
    assert np.all(np.argmax(p[..., 2], axis=1) == 0)
    np.testing.assert_allclose(p[:, 0, 2], np.sin(g.alpha), atol=1e-14)
    # sense: rotation by -omega about s, i.e. (p0 x p1) . s < 0 ("clockwise about +s")
    turn = np.sum(np.cross(p[:, 0], p[:, 1]) * s[:, 0], -1)
    assert np.all(turn < 0)


def test_telescope_frame_x_toward_spin_axis():
    g = _geom()
    tel = g.telescope_frames()
    x, y, z = tel[..., 0, :], tel[..., 1, :], tel[..., 2, :]
    s = g.spin_axes()
    # x_T is the unit tangent at p toward s: s = cos(alpha) p + sin(alpha) x_T
    np.testing.assert_allclose(s, np.cos(g.alpha) * z + np.sin(g.alpha) * x, atol=1e-14)
    np.testing.assert_allclose(np.cross(z, x), y, atol=1e-15)
    np.testing.assert_allclose(np.linalg.det(tel), 1.0, atol=1e-13)


def test_beam_frame_centre_and_rotation_axis():
    g = _geom()
    tel = g.telescope_frames()
    bf = g.beam_frames(coord="E")
    tb, pb = g.theta_b, g.phi_b
    b = np.sin(tb) * np.cos(pb) * tel[..., 0, :] + np.sin(tb) * np.sin(pb) * tel[..., 1, :] + np.cos(tb) * tel[..., 2, :]
    np.testing.assert_allclose(bf[..., 2, :], b, atol=1e-14)
    # the rotation axis a = z_T x b / |z_T x b| is fixed by the rotation, and the angle is theta_B
    a = np.cross(tel[..., 2, :], b)
    a /= np.linalg.norm(a, axis=-1, keepdims=True)
    # R a = a, written in each frame: components of a in the telescope and beam frames agree
    comp_t = np.einsum("...ij,...j->...i", tel, a)
    comp_b = np.einsum("...ij,...j->...i", bf, a)
    np.testing.assert_allclose(comp_t, comp_b, atol=1e-14)
    np.testing.assert_allclose(np.sum(bf[..., 0, :] * tel[..., 0, :], -1) > 0.99, True)
    np.testing.assert_allclose(np.einsum("...ij,...kj->...ik", bf, bf), np.broadcast_to(np.eye(3), bf.shape), atol=1e-14)


def test_on_axis_beam_is_telescope_frame():
    g = _geom(theta_b=0.0)
    np.testing.assert_allclose(g.beam_frames(coord="E"), g.telescope_frames(), atol=1e-15)


def test_galactic_frames_rotate_like_healpy():
    g = _geom()
    e, gal = g.beam_frames(coord="E"), g.beam_frames(coord="G")
    rot = hp.Rotator(coord=["E", "G"])
    for k in range(3):
        v = e[..., k, :].reshape(-1, 3).T
        np.testing.assert_allclose(np.asarray(rot(v)).T, gal[..., k, :].reshape(-1, 3), atol=1e-12)


def test_ring_chunks_equal_full():
    g = _geom(beta=np.radians(10.0), precession_period=5e6)
    full = g.beam_frames()
    np.testing.assert_allclose(np.concatenate([g.beam_frames(slice(0, 5)), g.beam_frames(slice(5, 12))]), full,
                               atol=0)


def test_precession_keeps_angle_to_anti_sun():
    g = _geom(beta=np.radians(10.0), precession_period=3e6, n_samples=8)
    s = g.spin_axes()
    lam = 2 * np.pi * np.arange(12) / 12
    f = np.stack([np.cos(lam), np.sin(lam), 0 * lam], -1)[:, None, :]
    np.testing.assert_allclose(np.sum(s * f, -1), np.cos(np.radians(10.0)), atol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(s, axis=-1), 1.0, atol=1e-14)


@pytest.mark.parametrize("coord", ["G", "E"])
def test_pointing_is_euler_angles_of_beam_frames(coord):
    g = _geom(beta=np.radians(10.0), precession_period=5e6)
    assert np.array_equal(g.pointing(coord=coord), frames_to_euler(g.beam_frames(coord=coord)))
    assert np.array_equal(g.pointing(slice(3, 7), coord), frames_to_euler(g.beam_frames(slice(3, 7), coord)))
    assert np.array_equal(g.pointing(slice(None)), g.pointing())
    assert g.pointing().shape == (12, 36, 3)


def test_sampler_is_the_shared_frame_construction():
    # ScanGeometry samples scan.frames at lambda_i = lambda0 + 2 pi i / n_s, omega_j = 2 pi j / n_p
    g = _geom(beta=np.radians(10.0), precession_period=5e6, lambda0=np.radians(10.0))
    i, j = np.arange(12), np.arange(36)
    f = np.broadcast_to(frames.anti_sun_direction(g.lambda0 + 2.0 * np.pi * i / 12)[:, None], (12, 36, 3))
    s = frames.spin_axis(f, g.times(), g.beta, g.precession_period)
    tel = frames.telescope_frames(s, 2.0 * np.pi * j / 36, g.alpha)
    q = frames.beam_offset_rotation(g.theta_b, g.phi_b)
    assert np.array_equal(g.telescope_frames(), tel)
    assert np.array_equal(g.beam_frames(coord="E"), frames.beam_frames(tel, q))
    assert np.array_equal(g.beam_frames(), frames.in_coord(frames.beam_frames(tel, q), "G"))
    with pytest.raises(ValueError, match="coord"):
        g.beam_frames(coord="C")


@pytest.mark.parametrize("field,value", [("alpha", 0.0), ("alpha", np.pi), ("theta_b", np.radians(95)),
                                         ("theta_b", 0.5 * np.pi), ("beta", 0.5 * np.pi),
                                         ("n_spin", 0), ("n_samples", 2.5), ("beta", -0.1), ("alpha", np.nan)])
def test_out_of_range_angles_raise(field, value):
    with pytest.raises(ValueError, match=field):
        _geom(**{field: value})


def test_out_of_range_angle_is_reported_in_degrees():
    # the angles are radians inside, degrees in the configuration: the message shows degrees
    with pytest.raises(ValueError, match=r"theta_b = (np\.float64\()?95\.0\b.*\[0, 90\) deg"):
        _geom(theta_b=np.radians(95.0))
    with pytest.raises(ValueError, match=r"alpha = (np\.float64\()?180\.0\b"):
        _geom(alpha=np.pi)


def test_precession_phase_and_sense_are_the_closed_form():
    # #2 written out in components: f = (cos l, sin l, 0), z x f = (-sin l, cos l, 0),
    # s = cos b f + sin b (cos v z + sin v z x f), v = 2 pi t / P (t the sample's time)
    beta, period = np.radians(10.0), 7.3e6
    g = _geom(beta=beta, precession_period=period, lambda0=np.radians(25.0), n_samples=8)
    t = g.times()
    lam = (np.radians(25.0) + 2 * np.pi * np.arange(12) / 12)[:, None] * np.ones((1, 8))
    v = 2 * np.pi * t / period
    want = np.stack([np.cos(beta) * np.cos(lam) - np.sin(beta) * np.sin(v) * np.sin(lam),
                     np.cos(beta) * np.sin(lam) + np.sin(beta) * np.sin(v) * np.cos(lam),
                     np.sin(beta) * np.cos(v)], -1)
    np.testing.assert_allclose(g.spin_axes(), want, rtol=0, atol=1e-14)  # the same sums in another order
    # the phases cover the cycle (the test is not at one special phase): t / P spans more than 4 rad
    assert np.ptp(v) > 4.0
    # at t = 0 the axis is tilted by beta toward ecliptic north; a quarter period later toward z x f
    s0 = frames.spin_axis(frames.anti_sun_direction(np.array([0.3])), np.array([0.0]), beta, period)[0]
    s1 = frames.spin_axis(frames.anti_sun_direction(np.array([0.3])), np.array([period / 4]), beta, period)[0]
    np.testing.assert_allclose(s0, [np.cos(beta) * np.cos(0.3), np.cos(beta) * np.sin(0.3), np.sin(beta)], atol=1e-15)
    np.testing.assert_allclose(s1, np.cos(beta) * np.array([np.cos(0.3), np.sin(0.3), 0])
                               + np.sin(beta) * np.array([-np.sin(0.3), np.cos(0.3), 0]), atol=1e-15)


def test_scan_geometry_defaults_are_the_papers():
    # the dataclass's defaults are the paper's scan, the same as the configuration's default (paper preset):
    # alpha = 80 deg, beam at (5.62, 126.03) deg, 180 rings of 180 samples over a Julian year, P = half a year
    g = ScanGeometry()
    assert (g.alpha, g.theta_b, g.phi_b) == (np.radians(80.0), np.radians(5.62), np.radians(126.03))
    assert (g.n_spin, g.n_samples, g.lambda0, g.beta) == (180, 180, 0.0, 0.0)
    assert (g.mission_duration, g.precession_period, g.spin_period) == (JULIAN_YEAR_S, 0.5 * JULIAN_YEAR_S, 60.0)
    assert scan_from_config(load_config(None).scan) == g
