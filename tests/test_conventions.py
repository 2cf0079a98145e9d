"""Pin the Euler-angle convention of ducc0.totalconvolve against a brute-force quadrature.

The claim (gsc_harmonic.conventions): Interpolator(theta, phi, psi) returns
integral s(n) b(R^T n) dOmega with R = R_z(phi) R_y(theta) R_z(psi), and
frames_to_euler() returns the (theta, phi, psi) whose R has columns x_bf, y_bf, z_bf.
The brute force evaluates an asymmetric band-limited beam at R^T n on an
exact Gauss-Legendre grid, independently of ducc0.
"""
import ducc0
import healpy as hp
import numpy as np
import pytest
from scipy.spatial.transform import Rotation
from scipy.special import sph_harm_y

from gsc_harmonic.conventions import (ecliptic_to_galactic_matrix, euler_to_frames, frames_to_euler,
                                      pattern_coords, rot_x, rot_y, rot_z, vec_to_ang)

L = 5


def _random_alm(rng, lmax):
    a = rng.normal(size=hp.Alm.getsize(lmax)) + 1j * rng.normal(size=hp.Alm.getsize(lmax))
    a[:lmax + 1] = a[:lmax + 1].real  # m = 0 real for a real field
    return a


def _evaluate(alm, lmax, theta, phi):
    out = np.zeros(np.shape(theta))
    for m in range(lmax + 1):
        for ell in range(m, lmax + 1):
            term = (alm[hp.Alm.getidx(lmax, ell, m)] * sph_harm_y(ell, m, theta, phi)).real
            out += term if m == 0 else 2.0 * term
    return out


def _grid():
    # 2L+2 Gauss-Legendre rings x 4L azimuths integrate products of two band-L functions exactly
    x, w = np.polynomial.legendre.leggauss(2 * L + 2)
    nphi = 4 * L + 4
    th, ph = np.meshgrid(np.arccos(x), 2 * np.pi * np.arange(nphi) / nphi, indexing="ij")
    wt = w[:, None] * (2 * np.pi / nphi) * np.ones_like(th)
    n = np.stack([np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph), np.cos(th)], -1)
    return th, ph, wt, n


def test_ducc0_euler_convention_brute_force(rng):
    slm, blm = _random_alm(rng, L), _random_alm(rng, L)
    th, ph, wt, n = _grid()
    sky = _evaluate(slm, L, th, ph)
    interp = ducc0.totalconvolve.Interpolator(sky=slm[None], beam=blm[None], separate=False, lmax=L, kmax=L,
                                              epsilon=1e-12, nthreads=1)
    ptg = np.array([[0.7, 1.3, 0.4], [2.1, 4.0, 2.5], [1.2, 0.3, -1.9]])
    got = interp.interpol(ptg)[0]
    for (theta, phi, psi), g in zip(ptg, got):
        frames = euler_to_frames(theta, phi, psi)  # rows x_bf, y_bf, z_bf
        tb, pb = pattern_coords(frames, n)
        expect = np.sum(sky * _evaluate(blm, L, tb, pb) * wt)
        # exact quadrature of band-limited functions: agreement to round-off (1e-10 relative)
        assert g == pytest.approx(expect, rel=1e-10, abs=1e-10 * np.abs(expect))
        # and the opposite psi sign is clearly wrong (guards against a symmetric test case)
        tb2, pb2 = pattern_coords(euler_to_frames(theta, phi, -psi), n)
        assert abs(np.sum(sky * _evaluate(blm, L, tb2, pb2) * wt) - g) > 1e-3 * abs(g)


def test_frames_to_euler_inverts(rng):
    rot = Rotation.random(200, random_state=np.random.RandomState(3)).as_matrix()
    frames = np.swapaxes(rot, -1, -2)  # rows = columns of R = rotated axes
    ang = frames_to_euler(frames)
    assert np.all((ang[:, 0] >= 0) & (ang[:, 0] <= np.pi))
    assert np.all((ang[:, 1] >= 0) & (ang[:, 1] < 2 * np.pi))
    back = euler_to_frames(ang[:, 0], ang[:, 1], ang[:, 2])
    np.testing.assert_allclose(back, frames, atol=1e-12)


def test_psi_is_angle_from_south_toward_east():
    # beam at the equator, phi = 0: e_theta = -z (south), e_phi = +y (east)
    for psi in (0.0, 0.5, 2.0, -1.0):
        x_bf = np.cos(psi) * np.array([0, 0, -1.0]) + np.sin(psi) * np.array([0, 1.0, 0])
        z_bf = np.array([1.0, 0, 0])
        frames = np.array([x_bf, np.cross(z_bf, x_bf), z_bf])
        theta, phi, got = frames_to_euler(frames)
        assert theta == pytest.approx(np.pi / 2) and phi == pytest.approx(0.0)
        assert got == pytest.approx(psi, abs=1e-14)


def test_pattern_coords_of_axes():
    frames = np.swapaxes(rot_z(0.3), -1, -2)
    th, ph = pattern_coords(frames, frames[0])  # x_bf itself: theta 90, phi 0
    assert th == pytest.approx(np.pi / 2) and ph == pytest.approx(0.0)
    th, ph = pattern_coords(frames, frames[1])
    assert ph == pytest.approx(np.pi / 2)
    th, ph = pattern_coords(frames, -frames[1])
    assert ph == pytest.approx(3 * np.pi / 2)  # phi_bf in [0, 2 pi)


def test_ecliptic_to_galactic_matrix_matches_healpy_known_points():
    m = ecliptic_to_galactic_matrix()
    np.testing.assert_allclose(m @ m.T, np.eye(3), atol=1e-12)
    # north ecliptic pole is at galactic (l, b) = (96.38, 29.81) deg (IAU values)
    v = m @ np.array([0, 0, 1.0])
    lon, lat = hp.vec2ang(v, lonlat=True)
    assert lon[0] == pytest.approx(96.38, abs=0.02) and lat[0] == pytest.approx(29.81, abs=0.02)


def test_elementary_rotations_are_active_and_counter_clockwise(rng):
    # rot_x, rot_y, rot_z are active right-handed rotations: scipy's rotation vector a * axis
    ang = rng.uniform(-np.pi, np.pi, 7)
    for rot, axis in ((rot_x, [1.0, 0, 0]), (rot_y, [0, 1.0, 0]), (rot_z, [0, 0, 1.0])):
        want = Rotation.from_rotvec(ang[:, None] * np.array(axis)).as_matrix()
        np.testing.assert_allclose(rot(ang), want, rtol=0, atol=1e-15)  # the same sines and cosines: round-off
    # a quarter turn takes each axis to the next one (x -> y -> z -> x)
    np.testing.assert_allclose(rot_x(np.pi / 2) @ [0, 1.0, 0], [0, 0, 1.0], atol=1e-15)
    np.testing.assert_allclose(rot_y(np.pi / 2) @ [0, 0, 1.0], [1.0, 0, 0], atol=1e-15)
    np.testing.assert_allclose(rot_z(np.pi / 2) @ [1.0, 0, 0], [0, 1.0, 0], atol=1e-15)


def test_vec_to_ang_of_vectors_of_any_length_is_healpys(rng):
    # colatitude and longitude of (..., 3) vectors do not depend on their length: healpy.vec2ang
    v = rng.normal(size=(500, 3)) * rng.uniform(0.01, 50.0, (500, 1))
    th, ph = vec_to_ang(v)
    th_hp, ph_hp = hp.vec2ang(v)
    np.testing.assert_allclose(th, th_hp, rtol=0, atol=1e-12)  # arccos of a normalised z: round-off
    np.testing.assert_allclose(ph, ph_hp, rtol=0, atol=1e-12)
    assert np.all((ph >= 0) & (ph < 2 * np.pi))
