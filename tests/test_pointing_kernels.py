"""The compiled pointing (scan.pointing_kernels) against numpy's quaternion_to_pointing, healpy and exact frames.

The kernels replace libm's arctangent by a polynomial one (within 4 ulp of pi), so their angles are
compared with the numpy formulas to a stated number of ulp, their pixels with ``healpy.ang2pix`` of
the angles they write, and the whole time line with the exact beam frames (``PlanckScan.beam_frames``).
"""
import math

import healpy as hp
import numpy as np
import pytest

from gsc_harmonic.conventions import frames_to_euler
from gsc_harmonic.scan.phase_pieces import PIECE, HalfPhase, spin_phase
from gsc_harmonic.scan.planck import PlanckScan
from gsc_harmonic.scan.pointing_kernels import BLOCK, held_pointing, quaternion_angles
from gsc_harmonic.scan.quaternions import pointing_to_quaternion, quaternion_to_pointing
from gsc_harmonic.units import JULIAN_YEAR_S

ULP = np.finfo(float).eps


def _wrapped(d):
    """d wrapped to (-pi, pi]."""
    return np.angle(np.exp(1j * d))


def test_angles_are_numpys_to_a_few_ulp_and_in_its_ranges():
    rng = np.random.default_rng(3)
    n = 20000
    q = rng.normal(size=(n, 4)) * np.exp(rng.uniform(-3, 3, (n, 1)))  # any norm: the angles do not depend on it
    # the poles of the map frame (x = y = 0, w = z = 0), components of either sign, zeros of both signs
    q[:200, 1:3] = 0.0
    q[200:400, [0, 3]] = 0.0
    q[400:600] = np.sign(rng.normal(size=(200, 4))) * np.array([1.0, 0.0, 0.0, 0.0])[rng.permutation(4)]
    q[600:700, 2] = -0.0
    w, x, y, z = (np.ascontiguousarray(q[:, i]) for i in range(4))
    ours, ref = quaternion_angles(w, x, y, z), quaternion_to_pointing(w, x, y, z)
    # every row: the same rotation (q and -q alike), to rounding
    unit = q / np.linalg.norm(q, axis=1)[:, None]
    assert np.max(np.abs(1.0 - np.abs(np.einsum("ij,ij->i", pointing_to_quaternion(ours), unit)))) < 1e-15
    # off the poles (there only phi + psi or phi - psi is defined, and atan2(0, -0) is pi for libm, 0 here):
    # theta = 2 atan2(.) is within twice the arctangent's 4 ulp of pi; phi, psi = a -+ b within two
    # arctangents' 4 ulp of pi each plus the rounding of the sum and of the 2 pi wrap
    off = (np.hypot(x, y) > 0.0) & (np.hypot(w, z) > 0.0)
    assert off.sum() > 19000
    assert np.max(np.abs(ours[:, 0] - ref[:, 0])) <= 8 * ULP * math.pi
    for col in (1, 2):
        assert np.max(np.abs(_wrapped(ours[off, col] - ref[off, col]))) <= 12 * ULP * math.pi, col
    assert ours[:, 0].min() >= 0.0 and ours[:, 0].max() <= math.pi
    assert ours[:, 1].min() >= 0.0 and ours[:, 1].max() <= 2.0 * math.pi
    assert ours[:, 2].min() >= -math.pi and ours[:, 2].max() < math.pi


def test_angles_invert_pointing_to_quaternion():
    rng = np.random.default_rng(4)
    n = 5000
    ptg = np.column_stack([np.arccos(rng.uniform(-1, 1, n)), rng.uniform(0, 2 * np.pi, n),
                           rng.uniform(-np.pi, np.pi, n)])
    q = pointing_to_quaternion(ptg)
    ours = quaternion_angles(*(np.ascontiguousarray(q[:, i]) for i in range(4)))
    # the round trip's rounding (the quaternion's ~1 ulp per component) on top of the arctangent's
    assert np.max(np.abs(ours[:, 0] - ptg[:, 0])) < 1e-14
    assert np.max(np.abs(_wrapped(ours[:, 1:] - ptg[:, 1:]))) < 1e-13


def test_held_pointing_blocks_and_pixels():
    """Pieces whose length is not a multiple of BLOCK, written at offsets: q = c A' + s B' row by row."""
    rng = np.random.default_rng(5)
    half = HalfPhase(1950.738)  # not a whole number: the steps and a rotation per piece
    tab_c, tab_s = half.kernel_table
    a, b = (v / np.linalg.norm(v) for v in rng.normal(size=(2, 4)))
    segs = [(PIECE - 3 * BLOCK - 7, PIECE), (5 * PIECE + 11, 5 * PIECE + 11 + BLOCK + 1)]
    rows, quats, at = [], [], 0
    for lo, hi in segs:
        j0, qa, qb = half.held_piece(lo, hi, a, b)
        rows.append((j0, hi - lo, at))
        quats.append((qa, qb))
        at += hi - lo
    nside = 256
    out, pix = np.full((at, 3), np.nan), np.full(at, -1, dtype=np.int64)
    held_pointing(np.array(rows), np.array(quats), tab_c, tab_s, nside, out, pix, 0, len(rows))
    for (j0, n, at0), (qa, qb), (lo, hi) in zip(rows, quats, segs):
        j = j0 + np.arange(n)
        q = [tab_c[j] * qa[c] + tab_s[j] * qb[c] for c in range(4)]
        np.testing.assert_array_equal(out[at0:at0 + n], quaternion_angles(*q))
        # and numpy's pointing of q = cos(omega/2) A + sin(omega/2) B from the spin phase itself (libm's cos,
        # sin and arctangents): the angle addition's ~1e-15 rad on top of the kernels' rounding
        om = 0.5 * spin_phase(np.arange(lo, hi), half.nu)
        q = [np.cos(om) * a[c] + np.sin(om) * b[c] for c in range(4)]
        ref = quaternion_to_pointing(*q)
        assert np.max(np.abs(_wrapped(out[at0:at0 + n] - ref))) < 1e-13
    np.testing.assert_array_equal(pix, hp.ang2pix(nside, out[:, 0], out[:, 1]))


@pytest.mark.parametrize("rate, motion", [(32.5123, "stepped"), (32.5, "continuous"), (32.5, "stepped")])
@pytest.mark.parametrize("nside", [1, 1024])
def test_time_line_pixels_are_healpys_of_its_angles(rate, motion, nside):
    scan = PlanckScan(sample_rate=rate, axis_motion=motion)
    det = scan.detectors[0]
    k0, n = 7_654_321, 300_000
    ptg, pix = np.empty((n, 3)), np.empty(n, dtype=np.int64)
    scan.pointing(k0, k0 + n, det, nthreads=2, out=ptg, pixel_nside=nside, pixel_out=pix)
    ref = hp.ang2pix(nside, ptg[:, 0], ptg[:, 1])
    diff = np.flatnonzero(pix != ref)
    # the kernel's cos theta comes from the quaternion, healpy's from theta: they may differ only where that
    # rounding (~1e-15) falls on a pixel edge, which a 1e-12 rad nudge of healpy's input must then cross
    assert diff.size <= 1e-4 * n, diff.size
    for i in diff:
        nudged = {int(hp.ang2pix(nside, ptg[i, 0] + e, ptg[i, 1] + f)) for e in (-1e-12, 0, 1e-12)
                  for f in (-1e-12, 0, 1e-12)}
        assert int(pix[i]) in nudged, i


# 32.5 Hz has a half-phase table; 32.5123 Hz does not (each piece's own angle addition), on blocks within
# one knot interval as on those that straddle a knot
@pytest.mark.parametrize("rate, motion", [(32.5123, "stepped"), (32.5, "continuous"), (32.5123, "continuous")])
def test_time_line_equals_exact_frames_deep_into_a_mission(rate, motion):
    """The compiled pointing against the beam frames computed from scratch, 3.5 years in."""
    scan = PlanckScan(sample_rate=rate, axis_motion=motion, mission_duration=4.0 * JULIAN_YEAR_S)
    det = scan.detectors[1]
    k0 = int(3.5 * JULIAN_YEAR_S * rate)
    n = 100_000
    ptg = scan.pointing(k0, k0 + n, det, nthreads=2)
    idx = np.arange(0, n, 97)
    ref = frames_to_euler(scan.beam_frames(k0 + idx, det))
    got = ptg[idx]

    def vec(p):
        return np.stack([np.sin(p[:, 0]) * np.cos(p[:, 1]), np.sin(p[:, 0]) * np.sin(p[:, 1]), np.cos(p[:, 0])], 1)

    # the quaternion path's own error (docs/conventions.md, "Fast pointing": below 1e-11 rad for the
    # continuous axis's knots, rounding for the held axis) dominates the arctangent's 1e-15
    assert np.max(np.linalg.norm(vec(ref) - vec(got), axis=1)) < 1e-10
    assert np.max(np.abs(_wrapped(ref[:, 2] - got[:, 2]))) < 1e-10
