"""Tests of the patterns on native GRASP grids (bilinear interpolation of power).

Expected values are worked out by hand from the literal files of test_grasp.py
(imported from there) with the bilinear formula

    J = (1-s)(1-t) J00 + s(1-t) J10 + (1-s) t J01 + s t J11,

s, t the fractional positions in the cell along its two axes.
"""
from __future__ import annotations

# ``rng`` is the seeded generator fixture of tests/conftest.py.
from pathlib import Path

import numpy as np
import pytest

from gsc_harmonic.beams.base import PatternDomainError
from gsc_harmonic.beams.grasp import Cut, read_cut, read_grd, write_cut
from gsc_harmonic.beams.gridded import (
    CutPattern,
    ThetaPhiGridPattern,
    UVGridPattern,
    pattern_from_grasp,
)
from gsc_harmonic.beams.grasp_sampling import sample_cut, sample_uv_grd
from test_grasp import TP_GRD, TWO_CUTS, UV_GRD

D = np.radians


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _uv_dir(u: float, v: float) -> tuple[float, float]:
    """(theta, phi) in radians of the direction with direction cosines (u, v)."""
    return float(np.arcsin(np.hypot(u, v))), float(np.mod(np.arctan2(v, u), 2 * np.pi))


# --------------------------------------------------------------------------- uv grid


def test_uv_pattern_nodes_and_bilinear(tmp_path):
    pat = pattern_from_grasp(_write(tmp_path, "uv.grd", UV_GRD))
    assert isinstance(pat, UVGridPattern)
    assert pat.name == "uv.grd[set 0]"
    # node (u, v) = (0.01, 0.0) is column 3, row 2: J = 3^2 + 2^2 + 1 = 14
    assert pat.power(*_uv_dir(0.01, 0.0)) == pytest.approx(14.0, rel=1e-12)
    # node (-0.01, 0.0): column 2, row 2: J = 2^2 + 2^2 + 1 = 9 (the other nodes lie outside
    # the coverage circle of radius 0.02)
    assert pat.power(*_uv_dir(-0.01, 0.0)) == pytest.approx(9.0, rel=1e-12)
    # off node (u, v) = (0.005, -0.015): u cell [-0.01, 0.01] (cols 2, 3), s = 0.015/0.02 = 0.75;
    # v cell [-0.02, 0] (rows 1, 2), t = 0.005/0.02 = 0.25;
    # J = 0.25*0.75*6 + 0.75*0.75*11 + 0.25*0.25*9 + 0.75*0.25*14 = 1.125 + 6.1875 + 0.5625 + 2.625 = 10.5
    assert pat.power(*_uv_dir(0.005, -0.015)) == pytest.approx(10.5, rel=1e-9)
    # beam centre u = v = 0: halfway between columns 2 and 3 on row 2: (9 + 14)/2
    assert pat.power(0.0, 0.0) == pytest.approx(11.5, rel=1e-12)
    # coverage: the largest circle inside u in [-0.03, 0.03], v in [-0.02, 0.02] has radius 0.02
    assert pat.theta_min == 0.0
    assert pat.theta_max == pytest.approx(np.arcsin(0.02), rel=1e-12)
    assert pat.theta_breaks.size == 0
    with pytest.raises(PatternDomainError):
        pat.power(np.arcsin(0.021), 0.0)


def test_uv_pattern_second_set_offset(tmp_path):
    # set 2 is shifted by (+DX, -DY): u in [-0.01, 0.05], v in [-0.04, 0.00]: the origin
    # is on its edge, so it does not contain the beam centre inside a cell
    p = _write(tmp_path, "uv.grd", UV_GRD)
    with pytest.raises(ValueError, match="beam centre"):
        pattern_from_grasp(p, set_index=1)
    with pytest.raises(IndexError):
        pattern_from_grasp(p, set_index=2)


def test_uv_pattern_reproduces_bilinear_function(rng):
    # J = 3 + 20 u - 10 v + 100 u v is bilinear in (u, v): interpolation is exact
    u = np.linspace(-0.05, 0.05, 11)
    v = np.linspace(-0.04, 0.06, 21)
    uu, vv = np.meshgrid(u, v)
    pat = UVGridPattern(u, v, 3 + 20 * uu - 10 * vv + 100 * uu * vv, name="linear")
    assert pat.theta_max == pytest.approx(np.arcsin(0.04))
    th = rng.uniform(0, pat.theta_max, 500)
    ph = rng.uniform(0, 2 * np.pi, 500)
    x, y = np.sin(th) * np.cos(ph), np.sin(th) * np.sin(ph)
    np.testing.assert_allclose(pat.power(th, ph), 3 + 20 * x - 10 * y + 100 * x * y, rtol=1e-12)


UV_KLIMIT = """\
uv grid, KLIMIT = 1: u, v = -0.02 .. 0.02 step 0.01, node (u, v) = (0.02, 0.02) missing
++++
1
1 3 2 1
0 0
-0.02 -0.02 0.02 0.02
5 5 1
""" + "1 5\n" + "1 0 0 0\n" * 5 + "1 5\n" + "1 0 0 0\n" * 5 + "1 5\n" + "1 0 0 0\n" * 5 \
    + "1 5\n" + "1 0 0 0\n" * 5 + "1 4\n" + "1 0 0 0\n" * 4


def test_uv_coverage_with_klimit_mask(tmp_path):
    # the cell [0.01, 0.02] x [0.01, 0.02] lacks a corner; its nearest point to the
    # origin is (0.01, 0.01): coverage radius hypot(0.01, 0.01) < 0.02
    pat = pattern_from_grasp(_write(tmp_path, "uvk.grd", UV_KLIMIT))
    assert pat.theta_max == pytest.approx(np.arcsin(np.hypot(0.01, 0.01)), rel=1e-12)
    assert pat.power(pat.theta_max, D(45.0)) == pytest.approx(1.0)
    with pytest.raises(PatternDomainError):
        pat.power(np.arcsin(0.0142), D(200.0))


# --------------------------------------------------------------------------- theta-phi grid


def test_theta_phi_pattern_klimit(tmp_path):
    pat = pattern_from_grasp(_write(tmp_path, "tp.grd", TP_GRD))
    assert isinstance(pat, ThetaPhiGridPattern)
    # row 3 (theta = 10) is partial: coverage stops at theta = 5 deg
    assert pat.theta_min == 0.0 and pat.theta_max == pytest.approx(D(5.0))
    np.testing.assert_allclose(pat.theta_breaks, D([0.0, 5.0]))
    np.testing.assert_allclose(pat.phi_nodes, D([0, 90, 180, 270]))
    # nodes: theta = 5: J = 1, 4, 9, 5 at phi = 0, 90, 180, 270
    np.testing.assert_allclose(pat.power(D(5.0), D([0, 90, 180, 270])), [1, 4, 9, 5], rtol=1e-12)
    # theta = 2.5, phi = 315: cell theta [0, 5] (s = 0.5), phi [270, 360 = 0] (t = 0.5, periodic);
    # corners 4 (0,270), 5 (5,270), 4 (0,360), 1 (5,360): J = (4 + 5 + 4 + 1)/4 = 3.5
    assert pat.power(D(2.5), D(315.0)) == pytest.approx(3.5, rel=1e-12)
    # theta = 4, phi = 30: s = 0.8, t = 1/3; corners (0,0)=4, (5,0)=1, (0,90)=4, (5,90)=4:
    # 0.2*(2/3)*4 + 0.8*(2/3)*1 + 0.2*(1/3)*4 + 0.8*(1/3)*4 = 2.4
    assert pat.power(D(4.0), D(30.0)) == pytest.approx(2.4, rel=1e-12)
    with pytest.raises(PatternDomainError):
        pat.power(D(6.0), 0.0)


def test_theta_phi_closed_and_open_circle():
    theta = D([0.0, 1.0, 2.0])
    J_open = np.array([[2.0, 2, 2, 2], [1, 2, 3, 4], [0, 1, 2, 3]])
    open_ = ThetaPhiGridPattern(theta, D([0, 90, 180, 270]), J_open, name="open")
    # [0, 360]: the last column repeats the first
    closed = ThetaPhiGridPattern(theta, D([0, 90, 180, 270, 360]),
                                 np.concatenate([J_open, J_open[:, :1]], axis=1), name="closed")
    th = D(np.array([0.5, 1.5, 1.9]))
    ph = D(np.array([300.0, 359.0, 10.0]))
    np.testing.assert_allclose(open_.power(th, ph), closed.power(th, ph), rtol=1e-13)
    # theta = 1.5 deg, phi = 315: s = 0.5 between rows 1, 2; t = 0.5 between 270 and 360:
    # (4 + 1 + 3 + 0)/4 = 2
    assert open_.power(D(1.5), D(315.0)) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="full circle"):
        ThetaPhiGridPattern(theta, D([0, 30, 60]), J_open[:, :3], name="partial")


def test_theta_phi_pole_is_averaged():
    pat = ThetaPhiGridPattern(D([0.0, 1.0]), D([0, 180]), [[1.0, 3.0], [5.0, 5.0]], name="pole")
    # the pole is one direction: its value is the mean (1 + 3)/2 = 2 for every azimuth
    np.testing.assert_allclose(pat.power(0.0, D([0.0, 90.0, 180.0])), 2.0)



def test_theta_phi_azimuths_starting_above_zero_wrap_around():
    # phi nodes 15, 105, 195, 285 deg, J constant in theta: J = 1, 2, 3, 4; an azimuth below the first
    # node lies in the closing cell [285, 375]: phi = 5 deg has t = (365 - 285)/90 = 8/9
    pat = ThetaPhiGridPattern(D([1.0, 2.0]), D([15.0, 105.0, 195.0, 285.0]), [[1.0, 2, 3, 4], [1, 2, 3, 4]],
                              name="shifted")
    assert pat.power(D(1.5), D(5.0)) == pytest.approx(4 + (1 - 4) * 8 / 9, rel=1e-12)
    assert pat.power(D(1.5), D(-40.0)) == pytest.approx(4 + (1 - 4) * 7 / 18, rel=1e-12)  # 320 deg: t = 35/90
    assert pat.power(D(1.5), D(60.0)) == pytest.approx(1.5, rel=1e-12)  # halfway 15 .. 105


@pytest.mark.parametrize("phi_deg, refused", [([0, 100, 200], True), ([0, 90, 180], True), ([0, 90, 180, 270], False),
                                              ([10, 130, 250], False)])
def test_theta_phi_circle_closing_gap_no_larger_than_the_largest_step(phi_deg, refused):
    # the gap that closes the circle (phi_0 + 360 - phi_last) may not exceed the largest step between nodes:
    # 160 > 100 and 180 > 90 leave part of the circle without data; 90 = 90 and 120 = 120 are a full circle
    theta = D([1.0, 2.0])
    J = np.ones((2, len(phi_deg)))
    if refused:
        with pytest.raises(ValueError, match="do not cover the full circle"):
            ThetaPhiGridPattern(theta, D(phi_deg), J, name="gap")
    else:
        assert ThetaPhiGridPattern(theta, D(phi_deg), J, name="gap").power(D(1.5), D(355.0)) == pytest.approx(1.0)


def test_theta_phi_closing_column_is_averaged_with_the_first():
    # [0, 360]: the phi = 360 column is the phi = 0 direction again; when the file's two differ, their mean
    theta = D([1.0, 2.0])
    pat = ThetaPhiGridPattern(theta, D([0, 120, 240, 360]), [[1.0, 5, 5, 3], [2.0, 5, 5, 6]], name="closed")
    np.testing.assert_allclose(pat.phi_nodes, D([0, 120, 240]))
    np.testing.assert_allclose(pat.node_power[:, 0], [2.0, 4.0], rtol=1e-15)  # (1 + 3)/2, (2 + 6)/2
    assert pat.power(D(1.0), D(360.0)) == pytest.approx(2.0, rel=1e-15)


def test_south_pole_keeps_ludwig3_q_u_per_azimuth_and_averages_i_v():
    # conventions #35: at theta = 180 deg Ludwig-3 turns by 2 phi, so Q3, U3 keep their value per azimuth;
    # J and V are one direction's and are averaged over the azimuths
    theta = D([0.0, 90.0, 180.0])
    phi = D([0.0, 90.0, 180.0, 270.0])
    J = np.array([[4.0, 4, 4, 4], [4, 4, 4, 4], [4, 6, 4, 6]])
    st = np.zeros((3, 3, 4))
    st[0, 2] = [1.0, -1.0, 1.0, -1.0]   # Q3 at the south pole (e.g. a co-polar field, basis turning by 2 phi)
    st[1, 2] = [0.5, -0.5, 0.5, -0.5]   # U3
    st[2, 2] = [0.2, 0.4, 0.2, 0.4]     # V: one direction, mean 0.3
    pat = ThetaPhiGridPattern(theta, phi, J, stokes3=st, name="south")
    ns = pat.node_stokes
    np.testing.assert_array_equal(ns[0, -1], st[0, 2])
    np.testing.assert_array_equal(ns[1, -1], st[1, 2])
    np.testing.assert_allclose(ns[2, -1], 0.3, rtol=1e-15)
    np.testing.assert_allclose(pat.node_power[-1], 5.0, rtol=1e-15)  # (4 + 6 + 4 + 6)/4


# --------------------------------------------------------------------------- cuts


def test_cut_pattern_unfolding_hand_file(tmp_path):
    pat = pattern_from_grasp(_write(tmp_path, "two.cut", TWO_CUTS))
    assert isinstance(pat, CutPattern)
    # half-planes: 0 (cut 0, theta' >= 0), 90 (cut 90, +), 180 (cut 0, theta' <= 0), 270 (cut 90, -)
    np.testing.assert_allclose(pat.phi_nodes, D([0, 90, 180, 270]))
    assert pat.theta_max == pytest.approx(D(10.0))
    np.testing.assert_allclose(pat.theta_breaks, D([0, 5, 10]))
    # phi <= 180 is theta' = theta on cut phi' = phi
    assert pat.power(D(5.0), D(90.0)) == pytest.approx(1.2996, rel=1e-12)  # a = 1.14
    assert pat.power(D(10.0), 0.0) == pytest.approx(1.21, rel=1e-12)  # a = 1.10
    # phi > 180 is theta' = -theta on cut phi' = phi - 180
    assert pat.power(D(5.0), D(270.0)) == pytest.approx(1.0816, rel=1e-12)  # cut 90, theta' = -5: a = 1.04
    assert pat.power(D(10.0), D(180.0)) == pytest.approx(0.81, rel=1e-12)  # cut 0, theta' = -10: a = 0.90
    # pole: mean of the cuts' theta' = 0 values (1.0 + 1.1881)/2 = 1.09405
    np.testing.assert_allclose(pat.power(0.0, D([0.0, 123.0, 270.0])), 1.09405, rtol=1e-12)
    # theta = 7.5, phi = 45: mean of (5,0)=1.1025, (10,0)=1.21, (5,90)=1.2996, (10,90)=1.4161 = 1.25705
    assert pat.power(D(7.5), D(45.0)) == pytest.approx(1.25705, rel=1e-12)
    # theta = 7.5, phi = 225: mean of (5,180)=0.9025, (10,180)=0.81, (5,270)=1.0816, (10,270)=0.9801 = 0.94355
    assert pat.power(D(7.5), D(225.0)) == pytest.approx(0.94355, rel=1e-12)
    # theta = 2.5, phi = 0: halfway between the pole 1.09405 and (5, 0) = 1.1025
    assert pat.power(D(2.5), 0.0) == pytest.approx((1.09405 + 1.1025) / 2, rel=1e-12)
    with pytest.raises(PatternDomainError):
        pat.power(D(10.5), 0.0)


def test_cut_pattern_unfolding_encoded(tmp_path):
    # J = g(theta', phi') = 2 + theta'/10 + phi'/100 on cuts phi' = 0, 30, ..., 150
    tp = np.arange(-20.0, 20.0 + 1e-9, 2.0)
    cuts = [Cut(header=f"phi' = {c}", v_ini=-20.0, v_inc=2.0, v_num=tp.size, c=c, icomp=3, icut=1, ncomp=2,
                field=np.array([np.sqrt(2 + tp / 10 + c / 100), np.zeros(tp.size)]))
            for c in np.arange(0.0, 180.0, 30.0)]
    p = write_cut(tmp_path / "enc.cut", cuts)
    pat = pattern_from_grasp(p)
    theta = np.arange(2.0, 20.0 + 1e-9, 2.0)  # nodes off the pole
    for c in np.arange(0.0, 180.0, 30.0):
        np.testing.assert_allclose(pat.power(D(theta), D(c)), 2 + theta / 10 + c / 100, rtol=1e-12)
        # phi = phi' + 180 is theta' = -theta on cut phi'
        np.testing.assert_allclose(pat.power(D(theta), D(c + 180)), 2 - theta / 10 + c / 100, rtol=1e-12)


def test_cut_pattern_rejects_bad_sets(tmp_path):
    cf = read_cut(_write(tmp_path, "two.cut", TWO_CUTS))
    c0, c90 = cf.cuts
    with pytest.raises(ValueError, match="same phi'"):
        CutPattern([c0, c0], name="dup")
    conical = Cut(header="h", v_ini=0, v_inc=1, v_num=5, c=10.0, icomp=3, icut=2, ncomp=2, field=np.ones((2, 5)))
    with pytest.raises(ValueError, match="ICUT = 2"):
        CutPattern([conical], name="conical")
    shifted = Cut(header="h", v_ini=-9.0, v_inc=5.0, v_num=5, c=90.0, icomp=3, icut=1, ncomp=2,
                  field=np.ones((2, 5)))
    with pytest.raises(ValueError, match="common theta nodes"):
        CutPattern([c0, shifted], name="shifted")


def test_cut_pattern_set_selection(tmp_path):
    # two sets (frequencies) in one file; the second has all amplitudes doubled
    second = TWO_CUTS
    for a in ("0.54 0.72", "0.57 0.76", "0.6 0.8", "0.63 0.84", "0.66 0.88"):
        x, y = (float(t) for t in a.split())
        second = second.replace(a, f"{2 * x!r} {2 * y!r}")
    p = _write(tmp_path, "two_sets.cut", TWO_CUTS + second)
    p0 = pattern_from_grasp(p, set_index=0)
    p1 = pattern_from_grasp(p, set_index=1)
    assert p1.name == "two_sets.cut[set 1]"
    assert p0.power(D(10.0), 0.0) == pytest.approx(1.21)
    assert p1.power(D(10.0), 0.0) == pytest.approx(4 * 1.21)


def test_one_sided_cuts():
    # cuts theta in [0, 20] at phi = 0, 90, 180, 270 (one half-plane each)
    th = np.arange(0.0, 21.0, 5.0)
    cuts = [Cut(header="h", v_ini=0.0, v_inc=5.0, v_num=th.size, c=c, icomp=3, icut=1, ncomp=2,
                field=np.array([np.full(th.size, 1.0 + c / 90), np.zeros(th.size)]))
            for c in (0.0, 90.0, 180.0, 270.0)]
    pat = CutPattern(cuts, name="one-sided")
    assert pat.theta_max == pytest.approx(D(20.0))
    # phi = 315 between 270 (J = 16) and 360 = 0 (J = 1)
    assert pat.power(D(10.0), D(315.0)) == pytest.approx((16 + 1) / 2)



def _one_sided(c, start, stop, step=5.0):
    th = np.arange(start, stop + 1e-9, step)
    return Cut(header="h", v_ini=start, v_inc=step, v_num=th.size, c=c, icomp=3, icut=1, ncomp=2,
               field=np.array([np.sqrt(1.0 + th / 10), np.zeros(th.size)]))


def test_polar_table_keeps_the_common_theta_range():
    # three cuts cover theta 0..20, one 5..20: the table keeps the common nodes 5, 10, 15, 20
    pat = CutPattern([_one_sided(c, 0.0, 20.0) for c in (0.0, 90.0, 180.0)] + [_one_sided(270.0, 5.0, 20.0)],
                     name="common")
    np.testing.assert_allclose(pat.theta_nodes, D([5.0, 10.0, 15.0, 20.0]), rtol=0, atol=1e-15)
    assert pat.theta_min == pytest.approx(D(5.0)) and pat.theta_max == pytest.approx(D(20.0))
    assert pat.power(D(10.0), D(45.0)) == pytest.approx(2.0, rel=1e-12)  # J = 1 + theta/10 deg on every cut


def test_polar_table_refuses_equally_many_but_different_theta_nodes():
    # common range [1, 20] deg: the 0..20 cuts keep 5, 10, 15, 20 and the 1..21 cut 1, 6, 11, 16 -- as many
    # nodes, at other colatitudes: refused, not interpolated as if they were the same
    cuts = [_one_sided(c, 0.0, 20.0) for c in (0.0, 90.0, 180.0)] + [_one_sided(270.0, 1.0, 21.0)]
    with pytest.raises(ValueError, match="not sampled on common theta nodes"):
        CutPattern(cuts, name="offset")


def test_negative_node_power_is_refused():
    # J is a power: a negative node value is an error naming the pattern, for every grid type
    with pytest.raises(ValueError, match=r"^tp: power has negative values \(min -1"):
        ThetaPhiGridPattern(D([0.0, 1.0]), D([0.0, 90.0, 180.0, 270.0]), [[1.0, 1, 1, 1], [-1.0, 1, 1, 1]], name="tp")
    u = np.linspace(-0.01, 0.01, 3)
    J = np.ones((3, 3))
    J[0, 0] = -0.5
    with pytest.raises(ValueError, match=r"^uv: power has negative values \(min -0.5"):
        UVGridPattern(u, u, J, name="uv")


# --------------------------------------------------------------------------- dispatch and samplers


def test_dispatch_by_content(tmp_path):
    assert isinstance(pattern_from_grasp(_write(tmp_path, "grid.txt", TP_GRD)), ThetaPhiGridPattern)
    assert isinstance(pattern_from_grasp(_write(tmp_path, "cuts.dat", TWO_CUTS)), CutPattern)


def _elliptic(theta, phi):
    """A test pattern: elliptical Gaussian core + floor, phi-independent at theta = 0."""
    s2 = D(0.4) ** 2
    return np.exp(-theta ** 2 * (1 + 0.5 * np.cos(2 * phi)) / (2 * s2)) + 1e-3 * (1 + np.cos(phi) * np.sin(theta))


def test_sample_uv_grd_round_trip(tmp_path):
    p = tmp_path / "main.grd"
    sample_uv_grd(_elliptic, p, du=0.0005, umax=0.03, cross_fraction=0.25)
    g = read_grd(p)
    assert (g.icomp, g.ncomp, g.igrid, g.sets[0].klimit) == (3, 2, 1, 0)
    s = g.sets[0]
    np.testing.assert_allclose(s.x, np.arange(-60, 61) * 0.0005, rtol=0, atol=1e-15)
    uu, vv = np.meshgrid(s.x, s.y)
    theta = np.arcsin(np.hypot(uu, vv))
    phi = np.arctan2(vv, uu)
    J = _elliptic(theta, phi)
    np.testing.assert_allclose(s.power(), J, rtol=1e-12)
    np.testing.assert_allclose(np.abs(s.field[1]) ** 2, 0.25 * J, rtol=1e-12)  # the cross-polar share
    pat = pattern_from_grasp(p)
    assert pat.theta_max == pytest.approx(np.arcsin(0.03))
    np.testing.assert_allclose(pat.J, J, rtol=1e-12)
    # off-node: bilinear error ~ (du/sigma_u)^2/8 ~ 6e-4 for du = 0.0005, sigma_u ~ sin(0.4 deg)/1.2
    th = np.linspace(0, pat.theta_max, 37)
    ph = np.linspace(0, 2 * np.pi, 37)
    np.testing.assert_allclose(pat.power(th, ph), _elliptic(th, ph), rtol=0, atol=2e-3)


def test_sample_uv_grd_klimit_beyond_horizon(tmp_path):
    g = sample_uv_grd(lambda t, p: np.ones_like(t), tmp_path / "wide.grd", du=0.25, umax=1.0)
    s = read_grd(tmp_path / "wide.grd").sets[0]
    assert s.klimit == 1 and g.sets[0].klimit == 1
    uu, vv = np.meshgrid(s.x, s.y)
    np.testing.assert_array_equal(s.mask, uu ** 2 + vv ** 2 <= 1.0)


def test_sample_cut_round_trip(tmp_path):
    p = tmp_path / "far.cut"
    sample_cut(_elliptic, p, dtheta_deg=0.5, dphi_deg=30.0, theta_max_deg=180.0)
    cf = read_cut(p)
    assert len(cf.cuts) == 6 and cf.cuts[0].v_num == 721
    assert cf.cuts[0].v[360] == 0.0
    pat = pattern_from_grasp(p)
    assert isinstance(pat, CutPattern) and pat.theta_max == pytest.approx(np.pi)
    tn, pn = pat.theta_nodes, pat.phi_nodes
    np.testing.assert_allclose(pn, D(np.arange(0.0, 360.0, 30.0)), atol=1e-12)
    expect = _elliptic(tn[:, None], pn[None, :])
    expect[-1, :] = expect[-1, :].mean()  # theta = 180 deg is one direction: mean over azimuths
    np.testing.assert_allclose(pat.node_power, expect, rtol=1e-12)
    np.testing.assert_allclose(pat.power(tn[:, None], pn[None, :]), expect, rtol=1e-12)


def test_sampler_argument_checks(tmp_path):
    with pytest.raises(ValueError):
        sample_cut(_elliptic, tmp_path / "x.cut", dtheta_deg=0.7, dphi_deg=10.0, theta_max_deg=5.0)
    with pytest.raises(ValueError):
        sample_cut(_elliptic, tmp_path / "x.cut", dtheta_deg=0.5, dphi_deg=7.0, theta_max_deg=5.0)
    with pytest.raises(ValueError):
        sample_uv_grd(_elliptic, tmp_path / "x.grd", du=0.0007, umax=0.01)
    with pytest.raises(ValueError):
        sample_uv_grd(_elliptic, tmp_path / "x.grd", du=0.001, umax=0.01, cross_fraction=1.5)
    with pytest.raises(ValueError):
        sample_uv_grd(lambda t, p: -np.ones_like(t), tmp_path / "x.grd", du=0.001, umax=0.01)
    assert not list(tmp_path.iterdir())


def test_sampler_refusals_name_the_argument(tmp_path):
    # theta' beyond 180 deg is not a direction of a polar cut; a cross-polar fraction outside [0, 1] is named
    with pytest.raises(ValueError, match="theta_max_deg = 181.0 exceeds 180"):
        sample_cut(_elliptic, tmp_path / "x.cut", dtheta_deg=1.0, dphi_deg=90.0, theta_max_deg=181.0)
    for f in (-0.25, 1.5):
        with pytest.raises(ValueError, match=rf"cross_fraction = {f} must lie in \[0, 1\]"):
            sample_uv_grd(_elliptic, tmp_path / "x.grd", du=0.001, umax=0.01, cross_fraction=f)
        with pytest.raises(ValueError, match=rf"cross_fraction = {f} must lie in \[0, 1\]"):
            sample_cut(_elliptic, tmp_path / "x.cut", dtheta_deg=1.0, dphi_deg=90.0, theta_max_deg=2.0,
                       cross_fraction=f)
    assert not list(tmp_path.iterdir())
    # the bounds themselves are allowed: f = 1 puts all the power in the cross-polar component
    g = sample_uv_grd(_elliptic, tmp_path / "all_cx.grd", du=0.001, umax=0.01, cross_fraction=1.0)
    np.testing.assert_array_equal(g.sets[0].field[0], 0.0)
