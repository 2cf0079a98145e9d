"""Compiled (numba) kernels of the fast pointing: quaternion -> (theta, phi, psi), HEALPix RING pixels.

The time line's pointing (:meth:`~gsc_harmonic.scan.planck.PlanckScan.pointing`, held axis or continuous
axis; where the phases repeat, on each period's first repeat, which is then copied) and the one-pass bin
stage (``pipeline.mission.one_pass_kernels``) use them.  Scalar arithmetic only; the callers prepare their
inputs.  The quaternion q = (w, x, y, z) of a pointing (theta, phi, psi) is that of
:mod:`gsc_harmonic.scan.quaternions` (R = R_z(phi) R_y(theta) R_z(psi); docs/conventions.md, "Fast pointing"):

* theta = 2 atan2(|(x, y)|, |(w, z)|), in [0, pi];
* with a = atan2(z, w), b = atan2(x, y): phi = a - b wrapped to [0, 2 pi] (2 pi only by rounding), psi = a + b
  wrapped to [-pi, pi),

the formulas of :func:`~gsc_harmonic.scan.quaternions.quaternion_to_pointing` (numpy), with the
arctangent :func:`atan2_fast` (within 4 ulp of pi of libm's) in place of libm's: the angles agree to
~1e-15 rad.  The pixel is HEALPix RING's (Gorski et al. 2005, ApJ 622, 759) of cos theta =
(w^2 + z^2 - x^2 - y^2) / |q|^2 and that phi, checked against ``healpy.ang2pix`` in
``tests/test_pointing_kernels.py`` and ``tests/test_one_pass.py``: the same except where the angles'
rounding (~1e-15 rad, for healpy's arithmetic as for this one) falls on a pixel edge.

The per-sample functions are branch-free so that their loops vectorise, and every kernel is compiled
with ``error_model="numpy"``: Python's model checks each division for a zero divisor, a branch that
stops the vectoriser (measured on the arithmetic of phi: 41 against 3.8 ns per sample).  The array
kernels release the GIL: callers run disjoint pieces on threads of their own.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["ATAN_COEFFS", "BLOCK", "atan2_fast", "ring_pixel", "ring_pixel_phi", "ring_pixels", "held_pointing",
           "knot_pointing", "quaternion_angles"]

_TAN_PI_8 = math.tan(math.pi / 8.0)


def _atan_coefficients(degree: int = 10) -> tuple[float, ...]:
    """atan(x) = x P(x^2) on |x| <= tan(pi/8): least-squares P of ``degree`` on 400 Chebyshev nodes in x^2.

    Max error 2.8e-16 over the interval (rounding), checked by ``tests/test_one_pass.py``; highest power first.
    """
    z_max = _TAN_PI_8 ** 2
    z = 0.5 * z_max * (1.0 - np.cos(np.pi * (np.arange(400) + 0.5) / 400))
    x = np.sqrt(z)
    return tuple(float(c) for c in np.polynomial.polynomial.polyfit(z, np.arctan(x) / x, degree)[::-1])


#: Horner coefficients (highest power of x^2 first) of atan(x) / x on |x| <= tan(pi/8)
ATAN_COEFFS = _atan_coefficients()
_C = ATAN_COEFFS


@numba.njit(cache=True, inline="always", error_model="numpy")
def atan2_fast(y: float, x: float) -> float:
    """atan2(y, x) in (-pi, pi], radians, within a few ulp of pi of libm's; branch-free (it vectorises).

    With m = min(|x|, |y|), M = max(|x|, |y|): atan(m / M) directly when m <= tan(pi/8) M, else
    pi/4 + atan((m - M) / (m + M)); one division either way.  atan2(0, 0) = 0, and a y of -0 counts as
    +0 (atan2(-0, -1) = +pi, not libm's -pi: the same direction once phi is wrapped to [0, 2 pi)).
    """
    ax, ay = abs(x), abs(y)
    mn, mx = min(ax, ay), max(ax, ay)
    big = mn > _TAN_PI_8 * mx
    num = mn - mx if big else mn
    den = mn + mx if big else mx
    t = num / den if den > 0.0 else 0.0
    z = t * t
    p = ((((((((((_C[0] * z + _C[1]) * z + _C[2]) * z + _C[3]) * z + _C[4]) * z + _C[5]) * z + _C[6]) * z
             + _C[7]) * z + _C[8]) * z + _C[9]) * z + _C[10])
    a = t * p + (0.25 * math.pi if big else 0.0)
    a = 0.5 * math.pi - a if ay > ax else a
    a = math.pi - a if x < 0.0 else a
    return -a if y < 0.0 else a


@numba.njit(cache=True, inline="always", error_model="numpy")
def ring_pixel_phi(r1: float, r2: float, phi: float, nside: int) -> int:
    """HEALPix RING pixel of the direction cos theta = (r1 - r2) / (r1 + r2), longitude phi in [0, 2 pi) (radians).

    r1 = cos^2(theta/2), r2 = sin^2(theta/2) up to a common positive factor (for a pointing's
    quaternion, w^2 + z^2 and x^2 + y^2), so that 1 - |cos theta| = 2 min(r1, r2) / (r1 + r2) keeps its
    precision at the poles.  Both zones are computed and one selected (no branch: the loop that calls
    it vectorises).  No integer division.
    """
    inv = 1.0 / (r1 + r2)
    z = (r1 - r2) * inv
    za = abs(z)
    tt = phi * (2.0 / math.pi)
    tt = tt - 4.0 if tt >= 4.0 else tt
    # equatorial zone, |z| <= 2/3
    nl4 = 4 * nside
    t1 = nside * (0.5 + tt)
    t2 = nside * z * 0.75
    jp = int(math.floor(t1 - t2))
    jm = int(math.floor(t1 + t2))
    ir = nside + 1 + jp - jm
    ip = (jp + jm - nside + (1 - (ir & 1)) + 1) >> 1  # floor division by 2, negative values included
    ip = ip - nl4 if ip >= nl4 else (ip + nl4 if ip < 0 else ip)
    equatorial = 2 * nside * (nside - 1) + (ir - 1) * nl4 + ip
    # polar caps
    tmp = nside * math.sqrt(6.0 * min(r1, r2) * inv)  # nside sqrt(3 (1 - |z|))
    ntt = min(math.floor(tt), 3.0)
    tp = tt - ntt
    jpp = int(math.floor(tp * tmp))
    jmp = int(math.floor((1.0 - tp) * tmp))
    irp = jpp + jmp + 1
    ipp = int(math.floor(tt * irp))
    ipp = ipp - 4 * irp if ipp >= 4 * irp else ipp
    polar = 2 * irp * (irp - 1) + ipp if z > 0.0 else 12 * nside * nside - 2 * irp * (irp + 1) + ipp
    return equatorial if za <= 2.0 / 3.0 else polar


@numba.njit(cache=True, inline="always", error_model="numpy")
def ring_pixel(r1: float, r2: float, sin_phi: float, cos_phi: float, nside: int) -> int:
    """:func:`ring_pixel_phi` at phi = atan2(sin_phi, cos_phi) (``sin_phi``, ``cos_phi`` up to a common factor > 0)."""
    phi = atan2_fast(sin_phi, cos_phi)
    return ring_pixel_phi(r1, r2, phi + 2.0 * math.pi if phi < 0.0 else phi, nside)


@numba.njit(cache=True, error_model="numpy")
def ring_pixels(r1, r2, sin_phi, cos_phi, nside: int):
    """:func:`ring_pixel` of arrays (n,): int64 (n,)."""
    out = np.empty(r1.shape[0], dtype=np.int64)
    for i in range(r1.shape[0]):
        out[i] = ring_pixel(r1[i], r2[i], sin_phi[i], cos_phi[i], nside)
    return out


#: samples per block of the pointing kernels: their per-sample temporaries (72 bytes each) stay in L1
BLOCK = 256


@numba.njit(cache=True, inline="always", error_model="numpy")
def _block_angles(n: int, q, ang, r) -> None:
    """ang[:, i] = (theta, phi, psi) and r[:, i] = (w^2 + z^2, x^2 + y^2) of the quaternions q[:, i], i < n.

    Contiguous rows in and out, so that the loop vectorises (writing the (N, 3) rows directly does not:
    48 against 11.6 ns per sample with pixels, one thread).
    """
    for i in range(n):
        w, x, y, z = q[0, i], q[1, i], q[2, i], q[3, i]
        r1 = w * w + z * z
        r2 = x * x + y * y
        a = atan2_fast(z, w)  # (phi + psi) / 2
        b = atan2_fast(x, y)  # (psi - phi) / 2
        phi = a - b
        psi = a + b
        psi = psi + 2.0 * math.pi if psi < -math.pi else psi
        ang[0, i] = 2.0 * atan2_fast(math.sqrt(r2), math.sqrt(r1))
        ang[1, i] = phi + 2.0 * math.pi if phi < 0.0 else phi
        ang[2, i] = psi - 2.0 * math.pi if psi >= math.pi else psi
        r[0, i] = r1
        r[1, i] = r2


@numba.njit(cache=True, inline="always", error_model="numpy")
def _block_store(n: int, ang, r, nside: int, out, pix, row: int) -> None:
    """out[row + i] = ang[:, i], and with nside > 0 pix[row + i] = the RING pixel (:func:`ring_pixel_phi`), i < n."""
    for i in range(n):
        out[row + i, 0] = ang[0, i]
        out[row + i, 1] = ang[1, i]
        out[row + i, 2] = ang[2, i]
    if nside > 0:
        for i in range(n):
            pix[row + i] = ring_pixel_phi(r[0, i], r[1, i], ang[1, i], nside)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def held_pointing(pieces, ab, tab_c, tab_s, nside: int, out, pix, lo_piece: int, hi_piece: int) -> None:
    """Pointing (and pixels) of pieces lo_piece ... hi_piece - 1 of a held axis: q = c_j A' + s_j B'.

    Parameters
    ----------
    pieces : int64 (P, 3)
        Per piece: index j0 into ``tab_*`` of its first sample, its number of samples n, and the row of
        ``out`` it starts at.
    ab : float64 (P, 2, 4)
        The piece's quaternions (A', B') (w, x, y, z): sample i of the piece has q = tab_c[j0 + i] A' +
        tab_s[j0 + i] B' (:meth:`~gsc_harmonic.scan.phase_pieces.HalfPhase.held_piece`).
    tab_c, tab_s : float64
        cos and sin of the half-phase table or steps (:attr:`~gsc_harmonic.scan.phase_pieces.HalfPhase.kernel_table`).
    nside : int
        Pixels of that HEALPix nside into ``pix`` (RING); 0: none.
    out : float64 (N, 3)
        (theta, phi, psi), radians.  Written.
    pix : int64 (N,)
        Written when nside > 0.
    """
    q = np.empty((4, BLOCK))
    ang = np.empty((3, BLOCK))
    r = np.empty((2, BLOCK))
    for pc in range(lo_piece, hi_piece):
        j0, n_piece, at = pieces[pc, 0], pieces[pc, 1], pieces[pc, 2]
        aw, ax, ay, az = ab[pc, 0, 0], ab[pc, 0, 1], ab[pc, 0, 2], ab[pc, 0, 3]
        bw, bx, by, bz = ab[pc, 1, 0], ab[pc, 1, 1], ab[pc, 1, 2], ab[pc, 1, 3]
        for b0 in range(0, n_piece, BLOCK):
            n = min(BLOCK, n_piece - b0)
            for i in range(n):
                cj, sj = tab_c[j0 + b0 + i], tab_s[j0 + b0 + i]
                q[0, i] = cj * aw + sj * bw
                q[1, i] = cj * ax + sj * bx
                q[2, i] = cj * ay + sj * by
                q[3, i] = cj * az + sj * bz
            _block_angles(n, q, ang, r)
            _block_store(n, ang, r, nside, out, pix, at + b0)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def knot_pointing(pieces, rot, tab_c, tab_s, start, step, knot0: int, knot_last: int, knots_per_sample: float,
                  nside: int, out, pix, lo_piece: int, hi_piece: int) -> None:
    """Pointing (and pixels) of pieces lo_piece ... hi_piece - 1 of a continuously moving axis.

    Sample k lies at x = k ``knots_per_sample`` = t / dt knots (t = k / f_s, dt the knot spacing; one
    multiplication, not two divisions: 18 against 22 ns per sample on one thread, x within an ulp),
    between knots j = floor(x), clamped to [``knot0``, ``knot_last``], and j + 1, at f = x - j.  Its
    axis quaternions are A = start[a] + f step[a] (a = 0 ... 3: w, x, y, z) and B = start[4 + a] +
    f step[4 + a], at column j - ``knot0``; q = cos(omega/2) A + sin(omega/2) B with
    cos(omega/2) = c_j ch - s_j sh, sin(omega/2) = c_j sh + s_j ch (c_j, s_j = tab_c, tab_s at j0 + i,
    :meth:`~gsc_harmonic.scan.phase_pieces.HalfPhase.kernel_piece`).  A block of :data:`BLOCK` samples
    within one knot interval takes that interval's columns once, as scalars: the same arithmetic, so the
    same bits, and a loop that vectorises (gathered per sample, the columns kept it from vectorising;
    docs/performance.md).  Otherwise as :func:`held_pointing`.

    Parameters
    ----------
    pieces : int64 (P, 4)
        Per piece: its first sample k, its number of samples n, the row of ``out`` it starts at, j0.
    rot : float64 (P, 2)
        Per piece: (ch, sh).
    start, step : float64 (8, J)
        The knot tables (A then B, each w, x, y, z).
    """
    q = np.empty((4, BLOCK))
    ang = np.empty((3, BLOCK))
    r = np.empty((2, BLOCK))
    for pc in range(lo_piece, hi_piece):
        k0, n_piece, at, j0 = pieces[pc, 0], pieces[pc, 1], pieces[pc, 2], pieces[pc, 3]
        ch, sh = rot[pc, 0], rot[pc, 1]
        for b0 in range(0, n_piece, BLOCK):
            n = min(BLOCK, n_piece - b0)
            first = max(min(int(math.floor(float(k0 + b0) * knots_per_sample)), knot_last), knot0)
            last = max(min(int(math.floor(float(k0 + b0 + n - 1) * knots_per_sample)), knot_last), knot0)
            if first == last:  # one knot interval (most blocks): its columns as scalars, so the loop vectorises
                col = first - knot0
                sa0, sa1, sa2, sa3 = start[0, col], start[1, col], start[2, col], start[3, col]
                sb0, sb1, sb2, sb3 = start[4, col], start[5, col], start[6, col], start[7, col]
                da0, da1, da2, da3 = step[0, col], step[1, col], step[2, col], step[3, col]
                db0, db1, db2, db3 = step[4, col], step[5, col], step[6, col], step[7, col]
                for i in range(n):
                    f = float(k0 + b0 + i) * knots_per_sample - first
                    cj, sj = tab_c[j0 + b0 + i], tab_s[j0 + b0 + i]
                    c = cj * ch - sj * sh
                    s = cj * sh + sj * ch
                    q[0, i] = (da0 * f + sa0) * c + (db0 * f + sb0) * s
                    q[1, i] = (da1 * f + sa1) * c + (db1 * f + sb1) * s
                    q[2, i] = (da2 * f + sa2) * c + (db2 * f + sb2) * s
                    q[3, i] = (da3 * f + sa3) * c + (db3 * f + sb3) * s
            else:  # per-sample gathers.  One loop over the runs of a knot for both cases was 0.5-1.1 ns per sample
                # slower (docs/performance.md), so the common case keeps its own loop
                for i in range(n):
                    x = float(k0 + b0 + i) * knots_per_sample
                    j = max(min(int(math.floor(x)), knot_last), knot0)  # x may round below the caller's first knot
                    f = x - j
                    col = j - knot0
                    cj, sj = tab_c[j0 + b0 + i], tab_s[j0 + b0 + i]
                    c = cj * ch - sj * sh
                    s = cj * sh + sj * ch
                    for h in range(4):
                        q[h, i] = ((step[h, col] * f + start[h, col]) * c
                                   + (step[4 + h, col] * f + start[4 + h, col]) * s)
            _block_angles(n, q, ang, r)
            _block_store(n, ang, r, nside, out, pix, at + b0)


@numba.njit(cache=True, error_model="numpy")
def quaternion_angles(w, x, y, z):
    """(theta, phi, psi) (n, 3), radians, of quaternions with components w, x, y, z (n,): the kernels' angles.

    The compiled counterpart of :func:`~gsc_harmonic.scan.quaternions.quaternion_to_pointing`, with the same
    ranges; the angles of :func:`held_pointing` and :func:`knot_pointing` for the same quaternions, bit for bit.
    """
    n = w.shape[0]
    out = np.empty((n, 3))
    q = np.empty((4, BLOCK))
    ang = np.empty((3, BLOCK))
    r = np.empty((2, BLOCK))
    no_pix = np.empty(0, dtype=np.int64)
    for b0 in range(0, n, BLOCK):
        m = min(BLOCK, n - b0)
        for i in range(m):
            q[0, i], q[1, i], q[2, i], q[3, i] = w[b0 + i], x[b0 + i], y[b0 + i], z[b0 + i]
        _block_angles(m, q, ang, r)
        _block_store(m, ang, r, 0, out, no_pix, b0)
    return out
