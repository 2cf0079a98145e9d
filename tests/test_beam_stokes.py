"""Beam Stokes parameters (docs/conventions.md, polarization): bases, GRASP conversions, copol, cuts, beam a_lm.

The hand-made table below is worked out on paper from the definitions:
Ludwig-3 x co-polar e_co = cos(phi) e_theta - sin(phi) e_phi, e_cx = sin(phi) e_theta + cos(phi) e_phi;
y co-polar (e_co, e_cx) = the x pair turned by 90 deg; circular e_rhc = (e_co - j e_cx) / sqrt 2,
e_lhc = (e_co + j e_cx) / sqrt 2; Stokes of (E1, E2): I = |E1|^2 + |E2|^2, Q = |E1|^2 - |E2|^2,
U = 2 Re(E1 E2*), V = 2 Im(E1 E2*); local Q + iU = exp(-2 i phi) (Q3 + iU3).
"""
from __future__ import annotations

from pathlib import Path

import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.beams.analytic import PolarizedGaussianPattern
from gsc_harmonic.beams.base import Pattern
from gsc_harmonic.beams.composite import PiecewisePattern
from gsc_harmonic.beams.expand import region_beam_alm
from gsc_harmonic.beams.grasp import Cut, CutFile, GraspFormatError, GrdFile, GrdSet, power, write_cut, write_grd
from gsc_harmonic.beams.grasp_sampling import matched_fields, sample_cut, sample_uv_grd
from gsc_harmonic.beams.gridded import CutPattern, ThetaPhiGridPattern, UVGridPattern, pattern_from_grasp
from gsc_harmonic.beams.regions import Region, integrated_stokes_fractions, split_regions
from gsc_harmonic.beams.stokes import (circular_to_ludwig3, field_stokes, ludwig3_to_local, local_to_ludwig3,
                                       theta_phi_to_ludwig3_fields)
from gsc_harmonic.config import ConfigError
from gsc_harmonic.config.sections import BeamConfig

D = np.radians
S2 = np.sqrt(2.0)
S3 = np.sqrt(3.0)

# (ICOMP, copol, (E1, E2), phi in deg) -> Ludwig-3 x (I, Q3, U3, V) and local (Q, U)
HAND = [
    # ICOMP 3, x co-polar: a pure co-polar field is Q3 = I; at phi = 45 deg it points 45 deg clockwise
    # from e_theta (x = cos45 e_theta - sin45 e_phi): local Q + iU = exp(-2i 45deg) = -i
    (3, "x", (1, 0), 45.0, (1, 1, 0, 0), (0, -1)),
    (3, "x", (1, 1), 0.0, (2, 0, 2, 0), (0, 2)),
    (3, "x", (1, 1j), 0.0, (2, 0, 0, -2), (0, 0)),       # co cx* = -j: V = -2
    (3, "x", (1, -1j), 30.0, (2, 0, 0, 2), (0, 0)),      # x - j y: right-hand circular, V = +I
    (3, "x", (2, 1), 90.0, (5, 3, 4, 0), (-3, -4)),      # exp(-i pi) (3 + 4i)
    # ICOMP 3, y co-polar: the same numbers, Q3 and U3 of the x reading negated, I and V kept
    (3, "y", (1, 0), 0.0, (1, -1, 0, 0), (-1, 0)),       # a y-polarized field at phi = 0 is along e_phi
    (3, "y", (1, 1), 0.0, (2, 0, -2, 0), (0, -2)),
    (3, "y", (1, 1j), 0.0, (2, 0, 0, -2), (0, 0)),
    # ICOMP 1: (E_theta, E_phi) at phi: co = cos E_th - sin E_ph, cx = sin E_th + cos E_ph
    (1, "x", (1, 0), 30.0, (1, 0.5, S3 / 2, 0), (1, 0)),  # along e_theta: local Q = I
    (1, "x", (0, 1), 90.0, (1, 1, 0, 0), (-1, 0)),      # e_phi at 90 deg is -x: co-polar; local Q = -I
    (1, "x", (1, 1j), 60.0, (2, 0, 0, -2), (0, 0)),      # V = 2 Im(E_th E_ph*) on any rotated basis
    (1, "y", (1, 1), 0.0, (2, 0, 2, 0), (0, 2)),         # copol does not apply to ICOMP 1
    # ICOMP 2: co = (R + L)/sqrt2, cx = j (L - R)/sqrt2, so Q3 + iU3 = 2 R L*, V = |R|^2 - |L|^2
    (2, "x", (1, 0), 0.0, (1, 0, 0, 1), (0, 0)),
    (2, "x", (0, 1), 0.0, (1, 0, 0, -1), (0, 0)),
    (2, "x", (1, 1), 45.0, (2, 2, 0, 0), (0, -2)),
    (2, "x", (1, 1j), 0.0, (2, 0, -2, 0), (0, -2)),      # 2 R L* = -2j
    (2, "y", (1, 1), 0.0, (2, -2, 0, 0), (-2, 0)),       # on the y pair: the x values' Q3, U3 negated
]


@pytest.mark.parametrize("icomp,copol,fields,phi_deg,l3,local", HAND)
def test_stokes_conversions_against_hand_table(icomp, copol, fields, phi_deg, l3, local):
    fld = np.array(fields, dtype=complex)[:, None]
    s = field_stokes(fld, icomp, D(phi_deg), copol)[:, 0]
    np.testing.assert_allclose(s, l3, atol=1e-14)
    q, u = ludwig3_to_local(s[1], s[2], D(phi_deg))
    np.testing.assert_allclose([q, u], local, atol=1e-14)
    np.testing.assert_allclose(local_to_ludwig3(q, u, D(phi_deg)), s[1:3], atol=1e-14)


def test_theta_phi_stokes_are_the_local_stokes(rng):
    """ICOMP 1 Stokes, rotated to the local basis, are |E_th|^2 - |E_ph|^2, 2 Re, 2 Im of (E_th, E_ph)."""
    et, ep = rng.normal(size=(2, 50)) + 1j * rng.normal(size=(2, 50))
    phi = rng.uniform(0, 2 * np.pi, 50)
    s = field_stokes(np.stack([et, ep]), 1, phi)
    q, u = ludwig3_to_local(s[1], s[2], phi)
    np.testing.assert_allclose(q, abs(et) ** 2 - abs(ep) ** 2, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(u, 2 * (et * np.conj(ep)).real, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(s[3], 2 * (et * np.conj(ep)).imag, rtol=1e-12, atol=1e-12)
    co, cx = theta_phi_to_ludwig3_fields(et, ep, phi)
    r, lh = (co + 1j * cx) / S2, (co - 1j * cx) / S2  # invert circular_to_ludwig3
    np.testing.assert_allclose(circular_to_ludwig3(r, lh), (co, cx), atol=1e-14)
    np.testing.assert_allclose(s[0], power(np.stack([et, ep])), rtol=0, atol=0)


# --------------------------------------------------------------------------- GRASP patterns


def _random_uv_grd(path: Path, rng, icomp: int) -> Path:
    n = 21
    fld = (rng.normal(size=(2, n, n)) + 1j * rng.normal(size=(2, n, n))) * (1 + np.arange(n))[None, None, :]
    s = GrdSet(xs=-0.02, ys=-0.02, xe=0.02, ye=0.02, nx=n, ny=n, klimit=0, ix=0, iy=0, field=fld,
               mask=np.ones((n, n), bool))
    return write_grd(path, GrdFile(path=None, header=["random"], ktype=1, icomp=icomp, ncomp=2, igrid=1, sets=[s]))


def _random_cuts(rng, icomp: int, ncomp: int = 2) -> list[Cut]:
    tp = np.arange(-20.0, 20.01, 2.0)
    return [Cut(header=f"c {c}", v_ini=-20.0, v_inc=2.0, v_num=tp.size, c=c, icomp=icomp, icut=1, ncomp=ncomp,
                field=rng.normal(size=(ncomp, tp.size)) + 1j * rng.normal(size=(ncomp, tp.size)))
            for c in np.arange(0.0, 180.0, 30.0)]


def _random_tp_grd(path: Path, rng, icomp: int) -> Path:
    nphi, nth = 13, 11  # phi 0..360 closed, theta 0..20
    fld = rng.normal(size=(2, nth, nphi)) + 1j * rng.normal(size=(2, nth, nphi))
    fld[:, :, -1] = fld[:, :, 0]
    if icomp == 3:  # the pole row of Ludwig-3 fields is one direction
        fld[:, 0, :] = fld[:, 0, :1]
    s = GrdSet(xs=0.0, ys=0.0, xe=360.0, ye=20.0, nx=nphi, ny=nth, klimit=0, ix=0, iy=0, field=fld,
               mask=np.ones((nth, nphi), bool))
    return write_grd(path, GrdFile(path=None, header=["random tp"], ktype=1, icomp=icomp, ncomp=2, igrid=7, sets=[s]))


def _patterns(tmp_path, rng, icomp, copol="x"):
    cuts = tmp_path / f"c{icomp}.cut"
    write_cut(cuts, CutFile(path=None, cuts=_random_cuts(np.random.default_rng(3), icomp)))
    return [pattern_from_grasp(_random_uv_grd(tmp_path / f"u{icomp}.grd", np.random.default_rng(1), icomp),
                               copol=copol),
            pattern_from_grasp(_random_tp_grd(tmp_path / f"t{icomp}.grd", np.random.default_rng(2), icomp),
                               copol=copol),
            pattern_from_grasp(cuts, copol=copol)]


@pytest.mark.parametrize("icomp", [1, 2, 3])
def test_grasp_stokes_intensity_is_power_bit_for_bit(tmp_path, rng, icomp):
    for pat in _patterns(tmp_path, rng, icomp):
        assert pat.polarized
        th = rng.uniform(0, pat.theta_max, 2000)
        ph = rng.uniform(0, 2 * np.pi, 2000)
        s = pat.stokes(th, ph)
        assert np.array_equal(s[0], pat.power(th, ph)), pat.name
        assert np.any(s[1] != 0) and np.any(s[2] != 0) and np.any(s[3] != 0)


def test_grasp_polar_tables_keep_the_unpolarized_power(tmp_path, rng):
    """The J table of a polar pattern is the same with and without Stokes companions."""
    cuts = _random_cuts(rng, 3)
    a = CutPattern(cuts)
    b = ThetaPhiGridPattern(a.theta_nodes, a.phi_nodes, a.node_power)  # unpolarized, the same nodes
    th = rng.uniform(0, a.theta_max, 500)
    ph = rng.uniform(0, 2 * np.pi, 500)
    assert np.array_equal(a.power(th, ph), b.power(th, ph))
    assert not b.polarized and np.all(b.stokes(th, ph)[1:] == 0)


@pytest.mark.parametrize("icomp", [2, 3])
def test_y_copolar_is_x_copolar_turned_by_90_degrees(tmp_path, rng, icomp):
    for px, py in zip(_patterns(tmp_path, rng, icomp, "x"), _patterns(tmp_path, rng, icomp, "y")):
        th = rng.uniform(0, px.theta_max, 500)
        ph = rng.uniform(0, 2 * np.pi, 500)
        sx, sy = px.stokes(th, ph), py.stokes(th, ph)
        np.testing.assert_array_equal(sy[0], sx[0])
        np.testing.assert_array_equal(sy[3], sx[3])
        # a basis turned by 90 deg: Q + iU -> exp(-2i pi/2) (Q + iU) = -(Q + iU)
        np.testing.assert_allclose(sy[1] + 1j * sy[2], np.exp(-1j * np.pi) * (sx[1] + 1j * sx[2]),
                                   rtol=0, atol=1e-12 * np.max(sx[0]))


def test_y_copolar_gaussian_is_the_x_one_rotated_about_the_axis():
    """A y co-polar beam is the x co-polar beam turned by 90 deg about z_bf: fields move with the beam."""
    px = PolarizedGaussianPattern(D(2.0), 1.3, D(20.0), cross_level=0.01, cross_phase_rad=0.7, cross_axis_rad=D(10))
    py = PolarizedGaussianPattern(D(2.0), 1.3, D(110.0), cross_level=0.01, cross_phase_rad=0.7, cross_axis_rad=D(100),
                                  copol="y")
    th = np.radians(np.linspace(0.1, 4.0, 40))
    ph = np.linspace(0, 2 * np.pi, 40, endpoint=False)
    sx = px.stokes(th, ph - np.pi / 2)
    sy = py.stokes(th, ph)
    # the local basis at (th, ph) is the basis at (th, ph - 90 deg) turned with the beam: same local Stokes
    np.testing.assert_allclose(sy, sx, rtol=1e-12, atol=1e-14)


def test_ideal_copolar_gaussian_stokes():
    p = PolarizedGaussianPattern(D(1.0))
    th = D(np.array([0.0, 0.2, 0.5, 1.5]))
    ph = np.array([0.0, 0.7, 2.0, 4.0])
    s = p.stokes(th, ph)
    J = p.power(th, ph)
    assert np.array_equal(s[0], J)
    np.testing.assert_allclose(s[1] + 1j * s[2], np.exp(-2j * ph) * J, atol=1e-15)
    assert np.all(s[3] == 0)
    co, cx = p.fields(th, ph)
    np.testing.assert_allclose(abs(co) ** 2, J, rtol=1e-15) and np.testing.assert_array_equal(cx, 0)
    sy = PolarizedGaussianPattern(D(1.0), copol="y").stokes(th, ph)
    np.testing.assert_allclose(sy[1] + 1j * sy[2], -np.exp(-2j * ph) * J, atol=1e-15)


def test_cut_unfolding_with_e_theta_e_phi_fields(rng):
    """The theta' < 0 half of a cut (E_theta, E_phi on the cut's own coordinates, both opposite to those of
    (|theta'|, phi' + 180 deg)) gives the Stokes of the phi' + 180 deg half-plane written explicitly."""
    pat = PolarizedGaussianPattern(D(6.0), 1.4, D(25.0), cross_level=0.05, cross_phase_rad=1.1, cross_axis_rad=D(70))
    tp = np.arange(-20.0, 20.01, 1.0)

    def e_theta_phi(theta, phi):  # x co-polar Ludwig-3 -> (E_theta, E_phi) of the direction (theta, phi)
        co, cx = pat.fields(theta, phi)
        return np.stack([np.cos(phi) * co + np.sin(phi) * cx, -np.sin(phi) * co + np.cos(phi) * cx])

    two_sided, one_sided = [], []
    for c in np.arange(0.0, 180.0, 15.0):
        th, ph = D(np.abs(tp)), np.where(tp >= 0, D(c), D(c + 180.0))
        f = e_theta_phi(th, ph)
        f[:, tp < 0] *= -1.0  # GRASP's theta' < 0: e_theta' = -e_theta, e_phi' = -e_phi
        two_sided.append(Cut(header="2", v_ini=-20.0, v_inc=1.0, v_num=tp.size, c=c, icomp=1, icut=1, ncomp=2,
                             field=f))
    for c in np.arange(0.0, 360.0, 15.0):
        th = D(tp[tp >= 0])
        one_sided.append(Cut(header="1", v_ini=0.0, v_inc=1.0, v_num=th.size, c=c, icomp=1, icut=1, ncomp=2,
                             field=e_theta_phi(th, np.full(th.size, D(c)))))
    a, b = CutPattern(two_sided), CutPattern(one_sided)
    th = rng.uniform(0, D(20.0), 3000)
    ph = rng.uniform(0, 2 * np.pi, 3000)
    sa, sb = a.stokes(th, ph), b.stokes(th, ph)
    np.testing.assert_allclose(sa, sb, rtol=0, atol=1e-13 * sa[0].max())
    # and at the nodes both are the analytic pattern's Stokes
    nth, nph = np.meshgrid(D(np.arange(1.0, 20.0, 1.0)), D(np.arange(0.0, 360.0, 15.0)), indexing="ij")
    np.testing.assert_allclose(a.stokes(nth, nph), pat.stokes(nth, nph), rtol=0, atol=1e-12)
    # flipping only one of E_theta, E_phi on the theta' < 0 side is wrong by order one
    bad = [Cut(header="x", v_ini=c.v_ini, v_inc=c.v_inc, v_num=c.v_num, c=c.c, icomp=1, icut=1, ncomp=2,
               field=np.stack([c.field[0], np.where(tp < 0, -c.field[1], c.field[1])])) for c in two_sided]
    back = np.mod(ph, 2 * np.pi) > np.pi
    assert np.max(np.abs(CutPattern(bad).stokes(th, ph)[2] - sb[2])[back]) > 0.1 * sa[0].max()


def test_ludwig3_cuts_need_no_sign_change(tmp_path):
    """Ludwig-3 fields written unchanged on both sides of each cut give the analytic Stokes everywhere."""
    pat = PolarizedGaussianPattern(D(6.0), 1.4, D(25.0), cross_level=0.05, cross_phase_rad=1.1, cross_axis_rad=D(70))
    sample_cut(pat.power, tmp_path / "p.cut", 0.5, 10.0, 20.0, field_fn=pat.fields)
    cp = pattern_from_grasp(tmp_path / "p.cut")
    nth, nph = np.meshgrid(D(np.arange(0.0, 20.0, 0.5)), D(np.arange(0.0, 360.0, 10.0)), indexing="ij")
    np.testing.assert_allclose(cp.stokes(nth, nph), pat.stokes(nth, nph), rtol=0, atol=1e-7)
    assert np.array_equal(cp.stokes(nth, nph)[0], cp.power(nth, nph))


def test_pole_is_the_limit_along_phi(tmp_path):
    pat = PolarizedGaussianPattern(D(3.0), 1.2, D(10.0), cross_level=0.05, cross_phase_rad=0.4)
    sample_cut(pat.power, tmp_path / "p.cut", 0.25, 10.0, 10.0, field_fn=pat.fields)
    sample_uv_grd(pat.power, tmp_path / "p.grd", 0.002, 0.1, field_fn=pat.fields)
    ph = np.linspace(0, 2 * np.pi, 13)
    for p in (pattern_from_grasp(tmp_path / "p.cut"), pattern_from_grasp(tmp_path / "p.grd"), pat):
        at_pole = p.stokes(np.zeros_like(ph), ph)
        near = p.stokes(np.full_like(ph, 1e-12), ph)
        np.testing.assert_allclose(at_pole, near, rtol=0, atol=1e-9)
        np.testing.assert_allclose(at_pole[1] + 1j * at_pole[2], np.exp(-2j * ph) * at_pole[0, 0], atol=1e-9)


def test_uv_grid_stokes_match_the_analytic_pattern(tmp_path):
    pat = PolarizedGaussianPattern(D(3.0), 1.2, D(10.0), cross_level=0.05, cross_phase_rad=0.4, copol="y")
    sample_uv_grd(pat.power, tmp_path / "p.grd", 0.001, 0.06, field_fn=pat.fields)
    uv = pattern_from_grasp(tmp_path / "p.grd", copol="y")
    assert isinstance(uv, UVGridPattern)
    th, ph = np.meshgrid(np.arcsin(np.arange(0.0, 0.05, 0.005)), D(np.arange(0, 360, 90.0)), indexing="ij")
    np.testing.assert_allclose(uv.stokes(th, ph), pat.stokes(th, ph), rtol=0, atol=1e-7)  # nodes (u, v on grid)
    x = pattern_from_grasp(tmp_path / "p.grd", copol="x").stokes(th, ph)
    np.testing.assert_allclose(x[1:3], -pat.stokes(th, ph)[1:3], rtol=0, atol=1e-7)


def test_matched_fields_keep_power_bit_for_bit_and_polarization(rng):
    J = 10 ** rng.uniform(-12, 1, 20000)
    frac = rng.choice([0.0, 1e-14, 1e-6, 0.01, 0.3, 0.5, 0.8, 1.0], J.size)
    delta = rng.uniform(0, 2 * np.pi, J.size)
    f = np.stack([np.sqrt((1 - frac) * J) + 0j, np.sqrt(frac * J) * np.exp(1j * delta)])
    m = matched_fields(f, J)
    assert np.array_equal(power(m), power(np.stack([np.sqrt(J) + 0j, np.zeros_like(J) + 0j])))
    s0, s1 = field_stokes(f, 3, 0.0), field_stokes(m, 3, 0.0)
    np.testing.assert_allclose(s1[1:] / J, s0[1:] / J, rtol=0, atol=1e-7)


# --------------------------------------------------------------------------- bad input


def test_icomp3_with_ncomp3_is_a_one_line_error(tmp_path):
    grd = tmp_path / "near.grd"
    grd.write_text("h\n++++\n1\n1 3 3 1\n0 0\n-1 -1 1 1\n2 2 0\n" + "1 0 0 0 0 0\n" * 4)
    with pytest.raises(GraspFormatError) as e:
        pattern_from_grasp(grd)
    msg = str(e.value)
    assert "\n" not in msg and str(grd) in msg and "NCOMP = 3" in msg and "ICOMP = 3" in msg and "line 4" in msg
    cut = tmp_path / "near.cut"
    cut.write_text("h\n-1 1 3 0 3 1 3\n" + "1 0 0 0 0 0\n" * 3)
    with pytest.raises(GraspFormatError) as e:
        pattern_from_grasp(cut)
    msg = str(e.value)
    assert "\n" not in msg and str(cut) in msg and "NCOMP = 3" in msg and "line 2" in msg
    with pytest.raises(GraspFormatError, match="NCOMP = 3 with ICOMP = 3"):
        field_stokes(np.ones((3, 2)), 3, 0.0, what="f")


def test_copol_key_is_checked():
    assert BeamConfig().copol == "x" and BeamConfig(copol="y").copol == "y"
    with pytest.raises(ConfigError) as e:
        BeamConfig(copol="z")
    msg = str(e.value)
    assert "\n" not in msg and "beam.copol" in msg and "'z'" in msg
    with pytest.raises(ValueError, match="copol = 'z'"):
        CutPattern(_random_cuts(np.random.default_rng(0), 3), copol="z")


# --------------------------------------------------------------------------- beam a_lm


def test_region_alm_pol_matches_healpy_map2alm():
    """T, E, B of a smooth polarized pattern against healpy.map2alm(pol=True) of its I, Q, U on a fine grid."""
    pat = PolarizedGaussianPattern(D(8.0), 1.3, D(30.0), cross_level=0.05, cross_phase_rad=0.8, cross_axis_rad=D(60))
    lmax, kmax, nside = 48, 6, 256
    region = split_regions(pat, edges=[D(60.0)], names=["near", "rest"])[0]
    whole = Region("all", pat, 0.0, np.pi)
    blm, integral = region_beam_alm(whole, lmax, kmax, pol=True)
    t_only, integral0 = region_beam_alm(whole, lmax, kmax)
    assert blm.shape == (3, hp.Alm.getsize(lmax, kmax)) and t_only.ndim == 1
    assert np.array_equal(blm[0], t_only) and integral == integral0
    errors = {}
    for ns in (nside // 2, nside):
        th, ph = hp.pix2ang(ns, np.arange(hp.nside2npix(ns)))
        ref = hp.map2alm(pat.stokes(th, ph)[:3], lmax=lmax, mmax=kmax, pol=True, iter=3)
        scale = np.max(np.abs(ref[0]))
        errors[ns] = [np.max(np.abs(blm[c] - ref[c])) / scale for c in range(3)]
    # agreement to 2e-5 of max |T| at nside 256 (E, B ~ 0.47 of it); the difference is healpy's pixel
    # quadrature: it falls as nside^-2 (~4x from nside 128), while the ring quadrature is exact
    assert max(errors[nside]) < 2e-5, errors
    assert all(e2 < e1 / 3 for e1, e2 in zip(errors[nside // 2], errors[nside])), errors
    assert np.max(np.abs(ref[1])) > 0.1 * scale and np.max(np.abs(ref[2])) > 0.1 * scale
    assert np.max(np.abs(-blm[1] - ref[1])) > 0.5 * scale  # the opposite E sign is far off
    # the region's T equals its intensity b_lk, bit for bit, with E and B beside it
    pr, _ = region_beam_alm(region, lmax, kmax, pol=True)
    assert np.array_equal(pr[0], region_beam_alm(region, lmax, kmax)[0])


class _MapPattern(Pattern):
    """I, Q, U maps (healpy RING) read back by bilinear interpolation, V = 0."""

    polarized = True

    def __init__(self, maps):
        self.maps = maps

    def _power(self, theta, phi):
        return hp.get_interp_val(self.maps[0], theta, phi)

    def _stokes(self, theta, phi):
        return np.stack([hp.get_interp_val(m, theta, phi) for m in self.maps] + [np.zeros(theta.shape)])


def test_region_alm_pol_signs_are_healpys():
    """An E-only (B-only) spin-2 pattern synthesised by healpy comes back as E (B) with healpy's sign."""
    lmax, kmax = 16, 4
    for comp in (1, 2):
        alm = np.zeros((3, hp.Alm.getsize(lmax, kmax)), complex)
        alm[comp, hp.Alm.getidx(lmax, 5, 2)] = 1.0 + 0.5j
        alm[0, hp.Alm.getidx(lmax, 0, 0)] = 10.0
        nside = 64
        pix = hp.alm2map(alm, nside, lmax=lmax, mmax=kmax, pol=True)
        ours, _ = region_beam_alm(Region("all", _MapPattern(pix), 0.0, np.pi), lmax, kmax, pol=True)
        other = 3 - comp
        k = hp.Alm.getidx(lmax, 5, 2)
        assert abs(ours[comp, k] - alm[comp, k]) < 0.05 * abs(alm[comp, k])
        assert abs(ours[other, k]) < 0.05 * abs(alm[comp, k])


def test_integrated_stokes_fractions_of_simple_patterns():
    ideal = split_regions(PolarizedGaussianPattern(D(2.0)), edges=[D(1.2), D(5.0)])
    fr = integrated_stokes_fractions(ideal)
    assert fr["main"]["cross_to_co"] == pytest.approx(0.0, abs=1e-12)
    assert fr["main"]["P"] == pytest.approx(1.0, rel=1e-12)  # |P| = I for a pure co-polar field
    assert abs(fr["main"]["Q"]) < 1e-12 and abs(fr["main"]["U"]) < 1e-12  # exp(-2i phi) integrates to 0
    unpol = integrated_stokes_fractions(split_regions(PolarizedGaussianPattern(D(2.0))._co))
    assert all(v["P"] == 0 and v["cross_to_co"] == 1.0 for v in unpol.values())


def test_piecewise_pattern_forwards_stokes():
    a = PolarizedGaussianPattern(D(2.0), cross_level=0.1, cross_phase_rad=0.5)
    b = PolarizedGaussianPattern(D(3.0), copol="y")
    whole = PiecewisePattern([a, b], [D(1.0)])
    th = D(np.array([0.2, 0.9, 1.1, 3.0]))
    ph = np.array([0.1, 1.0, 2.0, 3.0])
    s = whole.stokes(th, ph)
    assert whole.polarized
    np.testing.assert_array_equal(s[:, :2], a.stokes(th[:2], ph[:2]))
    np.testing.assert_array_equal(s[:, 2:], b.stokes(th[2:], ph[2:]))
    assert np.array_equal(s[0], whole.power(th, ph))


# --------------------------------------------------------------------------- ICOMP 1 node azimuths, reversed axes

def _grd_text(igrid: int, xs: float, ys: float, xe: float, ye: float, nx: int, ny: int, field) -> str:
    """A one-set KLIMIT = 0 .grd written by hand per the documented layout (x fastest), ICOMP = 1, NCOMP = 2."""
    lines = ["hand-written ICOMP 1 grid", "++++", "1", f"1 1 2 {igrid}", "0 0", f"{xs!r} {ys!r} {xe!r} {ye!r}",
             f"{nx} {ny} 0"]
    for j in range(ny):
        y = ys + (ye - ys) / (ny - 1) * j
        for i in range(nx):
            x = xs + (xe - xs) / (nx - 1) * i
            et, ep = field(x, y)
            lines.append(f"{et.real!r} {et.imag!r} {ep.real!r} {ep.imag!r}")
    return "\n".join(lines) + "\n"


def _local_of_e_theta_real(et):
    """Local Stokes of (E_theta, E_phi) = (et, j), et real: I = et^2 + 1, Q = et^2 - 1, U = 0, V = 2 Im(et (-j))."""
    return np.stack([et ** 2 + 1, et ** 2 - 1, np.zeros_like(et), -2 * et])


@pytest.mark.parametrize("reverse", [False, True])
def test_icomp1_uv_grid_stokes_are_the_local_stokes_at_the_nodes(tmp_path, reverse):
    # (E_theta, E_phi) = (2 + 50 u + 30 v, j): the Stokes on (e_theta, e_phi) follow from the fields alone,
    # whatever the node azimuth atan2(v, u); a grid written with XS > XE, YS > YE must give the same
    def field(u, v):
        return 2.0 + 50 * u + 30 * v + 0j, 1j
    lim = (0.02, 0.02, -0.02, -0.02) if reverse else (-0.02, -0.02, 0.02, 0.02)
    p = tmp_path / "e1.grd"
    p.write_text(_grd_text(1, *lim, 5, 5, field))
    pat = pattern_from_grasp(p)
    uu, vv = np.meshgrid(np.linspace(-0.02, 0.02, 5), np.linspace(-0.02, 0.02, 5))
    off = np.hypot(uu, vv) > 0  # the centre's Q, U are a limit along phi (conventions #35)
    inside = np.hypot(uu, vv) <= 0.02 + 1e-12  # nodes inside the coverage circle
    u, v = uu[off & inside], vv[off & inside]
    s = pat.stokes(np.arcsin(np.hypot(u, v)), np.mod(np.arctan2(v, u), 2 * np.pi))
    # at a node the bilinear weights are 0/1 to rounding: 1e-12 of I ~ 5
    np.testing.assert_allclose(s, _local_of_e_theta_real(2.0 + 50 * u + 30 * v), rtol=0, atol=1e-11)


@pytest.mark.parametrize("reverse", [False, True])
def test_icomp1_theta_phi_grid_stokes_are_the_local_stokes_at_the_nodes(tmp_path, reverse):
    # (E_theta, E_phi) = (2 + theta/10 deg + phi/100 deg, j), phi 0..330 step 30, theta 0..20 step 5;
    # written with XS > XE and YS > YE (reverse) the file holds the same nodes in the opposite order
    def field(phi, theta):
        return 2.0 + theta / 10 + phi / 100 + 0j, 1j
    lim = (330.0, 20.0, 0.0, 0.0) if reverse else (0.0, 0.0, 330.0, 20.0)
    p = tmp_path / "e1tp.grd"
    p.write_text(_grd_text(7, *lim, 12, 5, field))
    pat = pattern_from_grasp(p)
    th, ph = np.meshgrid(np.arange(5.0, 20.1, 5.0), np.arange(0.0, 331.0, 30.0), indexing="ij")
    s = pat.stokes(D(th), D(ph))
    np.testing.assert_allclose(s, _local_of_e_theta_real(2.0 + th / 10 + ph / 100), rtol=0, atol=1e-11)
