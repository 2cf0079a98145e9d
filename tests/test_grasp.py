"""Tests of the GRASP .grd / .cut readers and writers (parsing only).

The small files below are literal text; the node coordinates and powers they
must give are worked out by hand in the comments (GRASP definitions: node (i, j),
1-based, at x_i = XS + DX (i - 1) + IX DX, DX = (XE - XS)/(NX - 1), likewise y;
x varies fastest; KLIMIT = 1 rows give "IS IN" = first column, number of columns;
power = |E1|^2 + |E2|^2).
"""
from __future__ import annotations

# ``rng`` is the seeded generator fixture of tests/conftest.py.

import concurrent.futures
import re
from pathlib import Path

import numpy as np
import pytest

from gsc_harmonic.beams.grasp import (
    Cut,
    CutFile,
    GraspFormatError,
    GrdFile,
    GrdSet,
    power,
    read_cut,
    read_grd,
    write_cut,
    write_grd,
)


# --------------------------------------------------------------------------- hand-built files

# uv grid, NSET = 2, ICOMP = 3 (co, cx), NCOMP = 2, IGRID = 1.
# Set 1: XS, YS, XE, YE = -0.03, -0.02, 0.03, 0.02; NX = 4, NY = 3; IX = IY = 0.
#   DX = 0.06 / 3 = 0.02 -> u = -0.03, -0.01, 0.01, 0.03
#   DY = 0.04 / 2 = 0.02 -> v = -0.02, 0.00, 0.02
#   line of node (i, j): co = i + j*1j, cx = 1 + 0j  ->  J = i^2 + j^2 + 1:
#        i=1  i=2  i=3  i=4
#   j=1    3    6   11   18
#   j=2    6    9   14   21
#   j=3   11   14   19   26
# Set 2: same limits, centre IX = 1, IY = -1: every node moves by +DX in u, -DY in v:
#   u = -0.01, 0.01, 0.03, 0.05 ; v = -0.04, -0.02, 0.00
#   every node co = 0 + 2j, cx = 0 - 1j -> J = 4 + 1 = 5.
UV_GRD = """\
Hand-made uv test grid
FREQUENCY: 30 GHz
++++
1
2 3 2 1
0 0
1 -1
-0.03 -0.02 0.03 0.02
4 3 0
1 1 1 0
2 1 1 0
3 1 1 0
4 1 1 0
1 2 1 0
2 2 1 0
3 2 1 0
4 2 1 0
1 3 1 0
2 3 1 0
3 3 1 0
4 3 1 0
-0.03 -0.02 0.03 0.02
4 3 0
""" + "0 2 0 -1\n" * 12

UV_J_SET1 = np.array([[3.0, 6, 11, 18], [6, 9, 14, 21], [11, 14, 19, 26]])

# theta-phi grid (IGRID = 7: x = phi, y = theta, degrees), KLIMIT = 1, NSET = 1.
# XS, YS, XE, YE = 0, 0, 270, 10; NX = 4, NY = 3:
#   phi = 0, 90, 180, 270 ; theta = 0, 5, 10
# row 1 (theta = 0):  IS = 1, IN = 4; co = 2 every node            -> J = 4, 4, 4, 4
# row 2 (theta = 5):  IS = 1, IN = 4; co = 1, 2, 3, (2 with cx = 1) -> J = 1, 4, 9, 5
# row 3 (theta = 10): IS = 2, IN = 2: columns 2, 3 only (phi = 90, 180)
#                     co = 1, cx = 1j  -> 2 ;  co = 3j -> 9 ; columns 1, 4 not given.
TP_GRD = """\
theta-phi test grid with KLIMIT = 1
++++
1
1 3 2 7
0 0
0.0 0.0 270.0 10.0
4 3 1
1 4
2 0 0 0
2 0 0 0
2 0 0 0
2 0 0 0
1 4
1 0 0 0
2 0 0 0
3 0 0 0
2 0 1 0
2 2
1 0 0 1
0 3 0 0
"""

# Two polar cuts, theta' = -10, -5, 0, 5, 10 deg (V_INI = -10, V_INC = 5, V_NUM = 5),
# at phi' = C = 0 and 90 deg; the amplitude encodes the point: a = 1 + theta'/100 + phi'/1000.
# Cut phi' = 0 : co = 0.6 a + 0.8 a 1j, cx = 0  -> J = a^2
#   a = 0.90 0.95 1.00 1.05 1.10 ; J = 0.81 0.9025 1.0 1.1025 1.21
# Cut phi' = 90: co = 0, cx = a                 -> J = a^2
#   a = 0.99 1.04 1.09 1.14 1.19 ; J = 0.9801 1.0816 1.1881 1.2996 1.4161
TWO_CUTS = """\
Field data in cuts, phi' = 0
-10.0 5.0 5 0.0 3 1 2
0.54 0.72 0.0 0.0
0.57 0.76 0.0 0.0
0.6 0.8 0.0 0.0
0.63 0.84 0.0 0.0
0.66 0.88 0.0 0.0
Field data in cuts, phi' = 90
-10.0 5.0 5 90.0 3 1 2
0.0 0.0 0.99 0.0
0.0 0.0 1.04 0.0
0.0 0.0 1.09 0.0
0.0 0.0 1.14 0.0
0.0 0.0 1.19 0.0
"""


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def _replace_line(text: str, lineno: int, new: str) -> str:
    lines = text.splitlines()
    lines[lineno - 1] = new
    return "\n".join(lines) + "\n"


def _delete_line(text: str, lineno: int) -> str:
    lines = text.splitlines()
    del lines[lineno - 1]
    return "\n".join(lines) + "\n"


def _assert_error(path: Path, reader, lineno: int, *words: str) -> str:
    with pytest.raises(GraspFormatError) as info:
        reader(path)
    msg = str(info.value)
    assert path.name in msg, msg
    assert re.search(rf"\bline {lineno}\b", msg), msg
    for w in words:
        assert w in msg, msg
    return msg


# --------------------------------------------------------------------------- reading


def test_uv_grid_nodes_and_power(tmp_path):
    g = read_grd(_write(tmp_path, "uv.grd", UV_GRD))
    assert g.header == ["Hand-made uv test grid", "FREQUENCY: 30 GHz"]
    assert (g.ktype, g.icomp, g.ncomp, g.igrid, g.nset) == (1, 3, 2, 1, 2)
    s1, s2 = g.sets
    np.testing.assert_allclose(s1.x, [-0.03, -0.01, 0.01, 0.03], rtol=0, atol=1e-15)
    np.testing.assert_allclose(s1.y, [-0.02, 0.0, 0.02], rtol=0, atol=1e-15)
    assert s1.field.shape == (2, 3, 4) and s1.mask.all()
    # node (i=3, j=2) -> field[:, 1, 2]: co = 3 + 2j, cx = 1
    assert s1.field[0, 1, 2] == 3 + 2j and s1.field[1, 1, 2] == 1
    np.testing.assert_array_equal(s1.power(), UV_J_SET1)
    np.testing.assert_array_equal(power(s1.field), UV_J_SET1)
    # set centre offset IX = 1, IY = -1 shifts by one step
    assert (s2.ix, s2.iy) == (1, -1)
    np.testing.assert_allclose(s2.x, [-0.01, 0.01, 0.03, 0.05], rtol=0, atol=1e-15)
    np.testing.assert_allclose(s2.y, [-0.04, -0.02, 0.0], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(s2.power(), np.full((3, 4), 5.0))


def test_theta_phi_grid_klimit(tmp_path):
    g = read_grd(_write(tmp_path, "tp.grd", TP_GRD))
    assert g.igrid == 7 and g.nset == 1
    s = g.sets[0]
    assert s.klimit == 1
    np.testing.assert_allclose(s.x, [0, 90, 180, 270])  # phi, degrees
    np.testing.assert_allclose(s.y, [0, 5, 10])  # theta, degrees
    np.testing.assert_array_equal(s.mask, [[1, 1, 1, 1], [1, 1, 1, 1], [0, 1, 1, 0]])
    np.testing.assert_array_equal(s.power(), [[4, 4, 4, 4], [1, 4, 9, 5], [0, 2, 9, 0]])
    assert s.field[1, 2, 1] == 1j and s.field[0, 2, 2] == 3j
    assert np.all(s.field[:, 2, [0, 3]] == 0)


def test_two_cuts(tmp_path):
    cf = read_cut(_write(tmp_path, "two.cut", TWO_CUTS))
    assert len(cf.cuts) == 2
    c0, c90 = cf.cuts
    assert c0.header == "Field data in cuts, phi' = 0"
    assert (c0.v_ini, c0.v_inc, c0.v_num, c0.c, c0.icomp, c0.icut, c0.ncomp) == (-10, 5, 5, 0, 3, 1, 2)
    assert c90.c == 90.0
    np.testing.assert_allclose(c0.v, [-10, -5, 0, 5, 10])
    np.testing.assert_allclose(c0.power(), [0.81, 0.9025, 1.0, 1.1025, 1.21], rtol=1e-14)
    np.testing.assert_allclose(c90.power(), [0.9801, 1.0816, 1.1881, 1.2996, 1.4161], rtol=1e-14)
    assert c0.field[0, 1] == pytest.approx(0.57 + 0.76j)
    assert len(cf.cut_sets()) == 1


def test_cut_sets_split_repeated_azimuths(tmp_path):
    # the same two cuts twice (e.g. two frequencies) -> two sets
    cf = read_cut(_write(tmp_path, "twofreq.cut", TWO_CUTS + TWO_CUTS.replace("0.54", "0.55")))
    sets = cf.cut_sets()
    assert [len(s) for s in sets] == [2, 2]
    assert sets[1][0].field[0, 0].real == 0.55


def test_cut_sets_keep_fine_azimuth_steps_in_one_set():
    # cuts every 0.5 deg (C = 0, 0.5, 1, 1.5) are four azimuths of one set: C is compared to 1e-9 deg,
    # not to the degree (there 0.5 rounds to 0 and would start a second set)
    cuts = [Cut(header=f"phi' = {c}", v_ini=-1.0, v_inc=1.0, v_num=3, c=c, icomp=3, icut=1, ncomp=2,
                field=np.ones((2, 3))) for c in (0.0, 0.5, 1.0, 1.5)]
    assert [[c.c for c in st] for st in CutFile(path=None, cuts=cuts).cut_sets()] == [[0.0, 0.5, 1.0, 1.5]]
    # and the same four twice (two frequencies) are two sets of four
    assert [len(st) for st in CutFile(path=None, cuts=cuts + cuts).cut_sets()] == [4, 4]


def test_write_cut_refuses_a_header_the_reader_would_take_for_a_control_line(tmp_path):
    # a header of 7 numbers would be read back as the control line: refused before anything is written
    bad = Cut(header="-10.0 5.0 5 0.0 3 1 2", v_ini=-10.0, v_inc=5.0, v_num=5, c=0.0, icomp=3, icut=1, ncomp=2,
              field=np.ones((2, 5)))
    with pytest.raises(ValueError, match="looks like a control line"):
        write_cut(tmp_path / "x.cut", [bad])
    blank = Cut(header="  ", v_ini=-10.0, v_inc=5.0, v_num=5, c=0.0, icomp=3, icut=1, ncomp=2, field=np.ones((2, 5)))
    with pytest.raises(ValueError, match="blank header"):
        write_cut(tmp_path / "x.cut", [blank])
    assert not list(tmp_path.iterdir())


def test_fortran_number_forms(tmp_path):
    # 3-digit exponent without "E" and Fortran "D" exponents, as GRASP writes them
    text = TWO_CUTS.replace("0.54 0.72 0.0 0.0", "0.54D+00 0.72d0 0.1000000000-100 0.0")
    cf = read_cut(_write(tmp_path, "fortran.cut", text))
    f = cf.cuts[0].field
    assert f[0, 0] == pytest.approx(0.54 + 0.72j)
    assert f[1, 0].real == pytest.approx(1e-101, rel=1e-12)


def test_power_components():
    f = np.array([[3 + 4j], [1j], [2]])  # NCOMP = 3 adds |E3|^2
    np.testing.assert_array_equal(power(f), [25 + 1 + 4])
    assert power(f).dtype == np.float64


# --------------------------------------------------------------------------- round trips


def _random_set(rng, nx, ny, klimit, ncomp, ix=0, iy=0, xs=-0.01, ys=-0.02, xe=0.03, ye=0.02):
    fld = rng.normal(size=(ncomp, ny, nx)) + 1j * rng.normal(size=(ncomp, ny, nx))
    fld *= 10.0 ** rng.uniform(-8, 3, size=fld.shape)
    mask = np.ones((ny, nx), bool)
    if klimit:
        for j in range(ny):
            a = rng.integers(0, nx)
            b = rng.integers(a, nx + 1)
            mask[j] = False
            mask[j, a:b] = True  # b == a: an empty row (IN = 0)
    return GrdSet(xs=xs, ys=ys, xe=xe, ye=ye, nx=nx, ny=ny, klimit=klimit, ix=ix, iy=iy, field=fld, mask=mask)


@pytest.mark.parametrize("igrid,ncomp", [(1, 2), (7, 3)])
def test_grd_round_trip(tmp_path, rng, igrid, ncomp):
    sets = [_random_set(rng, 7, 5, 0, ncomp), _random_set(rng, 6, 9, 1, ncomp, ix=-2, iy=3,
                                                          xs=0.0, ys=0.0, xe=355.0, ye=12.5)]
    icomp = 3 if ncomp == 2 else 1  # Ludwig-3 co/cx fields have NCOMP = 2 only
    grd = GrdFile(path=None, header=["round trip", "  indented line"], ktype=1, icomp=icomp, ncomp=ncomp,
                  igrid=igrid, sets=sets)
    p = write_grd(tmp_path / "rt.grd", grd)
    back = read_grd(p)
    assert back.header == ["round trip", "  indented line"]
    assert (back.icomp, back.ncomp, back.igrid, back.nset) == (icomp, ncomp, igrid, 2)
    for a, b in zip(sets, back.sets):
        assert (a.nx, a.ny, a.klimit, a.ix, a.iy) == (b.nx, b.ny, b.klimit, b.ix, b.iy)
        np.testing.assert_array_equal(a.mask, b.mask)
        np.testing.assert_allclose(b.field, a.field, rtol=1e-12, atol=0)
        np.testing.assert_allclose(b.x, a.x, rtol=1e-12, atol=0)
        np.testing.assert_allclose(b.y, a.y, rtol=1e-12, atol=0)
    # no temporary file left behind
    assert [q.name for q in tmp_path.iterdir()] == ["rt.grd"]


def test_hand_file_round_trip(tmp_path):
    g = read_grd(_write(tmp_path, "uv.grd", UV_GRD))
    back = read_grd(write_grd(tmp_path / "uv2.grd", g))
    for a, b in zip(g.sets, back.sets):
        np.testing.assert_array_equal(a.field, b.field)
        np.testing.assert_array_equal(a.x, b.x)


def test_cut_round_trip(tmp_path, rng):
    cuts = []
    for k, c in enumerate([0.0, 10.0, 170.0]):
        ncomp = 2 if k < 2 else 3
        n = 11 + k
        fld = (rng.normal(size=(ncomp, n)) + 1j * rng.normal(size=(ncomp, n))) * 10.0 ** rng.uniform(-9, 2, (ncomp, n))
        cuts.append(Cut(header=f"cut number {k}", v_ini=-180.0 + k * 0.1, v_inc=0.1 * (k + 1), v_num=n, c=c,
                        icomp=(2, 3, 1)[k], icut=1, ncomp=ncomp, field=fld))
    p = write_cut(tmp_path / "rt.cut", CutFile(path=None, cuts=cuts))
    back = read_cut(p).cuts
    assert len(back) == 3
    for a, b in zip(cuts, back):
        assert (a.header, a.v_num, a.icomp, a.icut, a.ncomp) == (b.header, b.v_num, b.icomp, b.icut, b.ncomp)
        assert b.v_ini == pytest.approx(a.v_ini, rel=1e-12) and b.c == pytest.approx(a.c, rel=1e-12, abs=0)
        np.testing.assert_allclose(b.v, a.v, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(b.field, a.field, rtol=1e-12, atol=0)
    assert [q.name for q in tmp_path.iterdir()] == ["rt.cut"]


def test_writer_replaces_atomically(tmp_path, rng):
    p = tmp_path / "x.cut"
    p.write_text("old content\n")
    cut = Cut(header="h", v_ini=0, v_inc=1, v_num=2, c=0, icomp=3, icut=1, ncomp=2, field=np.ones((2, 2)))
    write_cut(p, [cut])
    assert read_cut(p).cuts[0].v_num == 2


def test_writer_rejects_unwritable_content():
    with pytest.raises(ValueError):
        GrdFile(path=None, header=["++++ would end the header"], ktype=1, icomp=3, ncomp=2, igrid=1,
                sets=[GrdSet(xs=0, ys=0, xe=1, ye=1, nx=2, ny=2, klimit=0, ix=0, iy=0,
                             field=np.ones((2, 2, 2)), mask=np.ones((2, 2), bool))])
    with pytest.raises(ValueError):  # KLIMIT = 0 cannot leave nodes out
        GrdSet(xs=0, ys=0, xe=1, ye=1, nx=2, ny=2, klimit=0, ix=0, iy=0,
               field=np.ones((2, 2, 2)), mask=np.array([[1, 0], [1, 1]], bool))
    with pytest.raises(ValueError):  # a KLIMIT row must be one run of columns
        GrdSet(xs=0, ys=0, xe=1, ye=1, nx=3, ny=1, klimit=1, ix=0, iy=0,
               field=np.ones((2, 1, 3)), mask=np.array([[1, 0, 1]], bool))


# --------------------------------------------------------------------------- bad input

# Line numbers of UV_GRD: 1-2 header, 3 "++++", 4 KTYPE, 5 NSET.., 6-7 centres,
# 8 limits, 9 "NX NY KLIMIT", 10-21 set-1 data, 22 limits, 23 sizes, 24-35 set-2 data.


def test_grd_without_plus_line_returns_promptly(tmp_path):
    p = _write(tmp_path, "noplus.grd", _delete_line(UV_GRD, 3))
    with concurrent.futures.ThreadPoolExecutor(max_workers=1) as ex:
        fut = ex.submit(read_grd, p)
        with pytest.raises(GraspFormatError) as info:
            fut.result(timeout=10)
    msg = str(info.value)
    assert "noplus.grd" in msg and "++++" in msg and "line 34" in msg  # the last of 34 lines


def test_empty_grd(tmp_path):
    _assert_error(_write(tmp_path, "empty.grd", ""), read_grd, 1, "++++")


@pytest.mark.parametrize(
    "lineno,new,words",
    [
        (4, "2", ["KTYPE = 2"]),
        (5, "2 3 2 5", ["IGRID = 5"]),
        (5, "2 7 2 1", ["ICOMP = 7"]),
        (5, "2 3 4 1", ["NCOMP = 4"]),
        (5, "2 3 3 1", ["NCOMP = 3 with ICOMP = 3", "NCOMP = 2"]),  # Ludwig-3 co/cx: no near-field component
        (5, "0 3 2 1", ["NSET = 0"]),
        (5, "2 3 2", ["expected 4 integers"]),
        (6, "0 zero", ["IY", "'zero'"]),
        (8, "-0.03 -0.02 0.03", ["expected 4 reals"]),
        (8, "-0.03 -0.02 nan 0.02", ["XE", "not finite"]),
        (9, "0 3 0", ["NX = 0"]),
        (9, "4 -1 0", ["NY = -1"]),
        (9, "4 3 2", ["KLIMIT = 2"]),
        (9, "4.0 3 0", ["NX", "not an integer"]),
        (12, "3 1 1", ["expected 4 reals", "found 3"]),
        (12, "3 1 1 0 7", ["found 5"]),
        (13, "nan 1 1 0", ["Re E1", "not finite"]),
        (14, "1 1 -inf 0", ["Re E2", "not finite"]),
        (15, "1 x 1 0", ["Im E1", "'x'"]),
        (30, "0 2 0 inf", ["Im E2", "set 2"]),
    ],
)
def test_grd_bad_lines(tmp_path, lineno, new, words):
    p = _write(tmp_path, "bad.grd", _replace_line(UV_GRD, lineno, new))
    _assert_error(p, read_grd, lineno, *words)


def test_grd_truncated(tmp_path):
    lines = UV_GRD.splitlines()[:-2]  # 33 lines left, two nodes of set 2 missing
    p = _write(tmp_path, "trunc.grd", "\n".join(lines) + "\n")
    _assert_error(p, read_grd, 34, "end of file", "set 2")
    p = _write(tmp_path, "trunc2.grd", "\n".join(UV_GRD.splitlines()[:8]) + "\n")  # stops before NX NY
    _assert_error(p, read_grd, 9, "end of file", "NX")


def test_grd_extra_content(tmp_path):
    p = _write(tmp_path, "extra.grd", UV_GRD + "\n1 2 3 4\n")
    _assert_error(p, read_grd, 37, "after the last")


# The smallest grids with a zero step: NX = 2 (or NY = 2) nodes on one x (y), written by hand.
_TWO_NODE_GRD = """\
two-node grid
++++
1
1 3 2 1
0 0
{limits}
{size} 0
""" + "1 0 0 0\n" * 4


@pytest.mark.parametrize("limits,size,words", [
    ("0.01 -0.01 0.01 0.01", "2 2", ["XS = XE = 0.01 with NX = 2 > 1", "DX = 0"]),
    ("-0.01 0.02 0.01 0.02", "2 2", ["YS = YE = 0.02 with NY = 2 > 1", "DY = 0"]),
    ("0.01 0.02 0.01 0.02", "1 4", ["YS = YE = 0.02 with NY = 4 > 1"]),  # NX = 1: XS = XE is fine, NY is not
])
def test_grd_zero_step_with_two_nodes(tmp_path, limits, size, words):
    # the check applies from N = 2 nodes (one step) on, on the limits line (line 6)
    p = _write(tmp_path, "flat2.grd", _TWO_NODE_GRD.format(limits=limits, size=size))
    _assert_error(p, read_grd, 6, *words)


def test_grd_one_node_axis_has_no_step(tmp_path):
    # NX = 1 with XS = XE (a single column) is a valid grid: DX = 0 by definition, x = XS
    s = read_grd(_write(tmp_path, "col.grd", _TWO_NODE_GRD.format(limits="0.01 -0.03 0.01 0.03", size="1 4"))).sets[0]
    assert s.dx == 0.0 and s.x.tolist() == [0.01]
    np.testing.assert_allclose(s.y, [-0.03, -0.01, 0.01, 0.03], rtol=0, atol=1e-17)  # DY = 0.06 / 3


# TP_GRD lines: 8 "1 4", 13 "1 4", 18 "2 2" (row limits), 19-20 row-3 data.
@pytest.mark.parametrize(
    "lineno,new,words",
    [
        (18, "0 2", ["IS = 0", "NX = 4"]),
        (18, "3 3", ["IS + IN - 1 = 5", "NX = 4"]),
        (18, "2 -1", ["IN = -1"]),
        (13, "1", ["expected 2 integers"]),
    ],
)
def test_grd_bad_klimit_rows(tmp_path, lineno, new, words):
    p = _write(tmp_path, "klim.grd", _replace_line(TP_GRD, lineno, new))
    _assert_error(p, read_grd, lineno, *words)


def test_grd_klimit_row_count_mismatch(tmp_path):
    # row 3 claims 3 points but only 2 lines follow: the reader hits end of file
    p = _write(tmp_path, "klim3.grd", _replace_line(TP_GRD, 18, "2 3"))
    _assert_error(p, read_grd, 21, "end of file", "row 3")


# TWO_CUTS lines: 1 header, 2 control, 3-7 data; 8 header, 9 control, 10-14 data.
@pytest.mark.parametrize(
    "lineno,new,words",
    [
        (2, "-10.0 5.0 5 0.0 3 1", ["expected 7 values"]),
        (2, "-10.0 5.0 5 0.0 8 1 2", ["ICOMP = 8"]),
        (9, "-10.0 5.0 5 90.0 3 4 2", ["ICUT = 4"]),
        (9, "-10.0 5.0 5 90.0 3 1 1", ["NCOMP = 1"]),
        (9, "-10.0 5.0 5 90.0 3 1 3", ["NCOMP = 3 with ICOMP = 3", "NCOMP = 2"]),
        (9, "-10.0 5.0 0 90.0 3 1 2", ["V_NUM = 0"]),
        (2, "-10.0 five 5 0.0 3 1 2", ["V_INC", "'five'"]),
        (2, "-10.0 5.0 5.5 0.0 3 1 2", ["V_NUM", "not an integer"]),
        (4, "0.57 0.76 0.0", ["expected 4 reals"]),
        (5, "0.6 NaN 0.0 0.0", ["Im E1", "not finite"]),
        (12, "0.0 0.0 1.09 abc", ["Im E2", "'abc'"]),
        (13, "0.0 0.0 inf 0.0", ["Re E2", "not finite"]),
    ],
)
def test_cut_bad_lines(tmp_path, lineno, new, words):
    p = _write(tmp_path, "bad.cut", _replace_line(TWO_CUTS, lineno, new))
    _assert_error(p, read_cut, lineno, *words)


def test_cut_short_before_next_header(tmp_path):
    # delete one point of cut 1: its 5th point would be the next cut's header (line 7)
    p = _write(tmp_path, "short.cut", _delete_line(TWO_CUTS, 5))
    _assert_error(p, read_cut, 7, "cut 1", "only 4 of V_NUM = 5")


def test_cut_short_before_eof(tmp_path):
    lines = TWO_CUTS.splitlines()[:-2]  # cut 2 has 3 of 5 points
    p = _write(tmp_path, "short2.cut", "\n".join(lines) + "\n")
    _assert_error(p, read_cut, 13, "cut 2", "3 of V_NUM = 5")


def test_cut_control_line_missing_at_eof(tmp_path):
    p = _write(tmp_path, "hdronly.cut", TWO_CUTS + "A header and nothing else\n")
    _assert_error(p, read_cut, 16, "end of file", "cut 3")


def test_empty_cut_file(tmp_path):
    _assert_error(_write(tmp_path, "empty.cut", "\n\n"), read_cut, 2, "no cut")


def test_crlf_line_endings(tmp_path):
    p = tmp_path / "dos.cut"
    p.write_bytes(TWO_CUTS.replace("\n", "\r\n").encode())
    np.testing.assert_allclose(read_cut(p).cuts[1].power(), [0.9801, 1.0816, 1.1881, 1.2996, 1.4161], rtol=1e-14)
    bad = _replace_line(TWO_CUTS, 12, "0.0 0.0 1.09 abc").replace("\n", "\r\n")
    p.write_bytes(bad.encode())
    _assert_error(p, read_cut, 12, "'abc'")
