"""Compiled (numba) kernels of the one-pass bin stage: HEALPix RING pixels, cos/sin 2psi, Lagrange weights, sums.

Scalar arithmetic only; :mod:`.one_pass` prepares their inputs and reads their sums.  Every
convention is the project's: the quaternion q = (w, x, y, z) of a pointing (theta, phi, psi) is
that of :mod:`gsc_harmonic.scan.quaternions` (R = R_z(phi) R_y(theta) R_z(psi)), with

* cos theta = (w^2 + z^2 - x^2 - y^2) / |q|^2;
* e^{i phi} proportional to (w + i z)(y - i x), since phi = atan2(z, w) - atan2(x, y);
* e^{i psi} proportional to (w + i z)(y + i x), since psi = atan2(z, w) + atan2(x, y),

so cos 2psi and sin 2psi need no trigonometric function, and phi one arctangent
(:func:`atan2_fast`).  The pixel is HEALPix RING's (Gorski et al. 2005, eqs. 4-10 of the
pixelisation), checked against ``healpy.ang2pix`` in ``tests/test_one_pass.py``.  An arctangent
2.2e-16 from the exact one could move a sample lying within ~1e-15 of a pixel boundary; where an
edge coordinate falls within :data:`EDGE_GUARD` of a whole number the pixel is recomputed with
``math.atan2`` (libm), so the pixel is that of the exact angle.
"""
from __future__ import annotations

import math

import numba
import numpy as np

__all__ = ["ATAN_COEFFS", "EDGE_GUARD", "atan2_fast", "ring_pixel", "lagrange6", "bin_circle_pieces"]

_TAN_PI_8 = math.tan(math.pi / 8.0)


def _atan_coefficients(degree: int = 12) -> np.ndarray:
    """atan(x) = x P(x^2) on |x| <= tan(pi/8): least-squares P of ``degree`` on 400 Chebyshev nodes in x^2.

    Max error 2.2e-16 (rounding) over the interval, checked by ``tests/test_one_pass.py``.
    """
    z_max = _TAN_PI_8 ** 2
    z = 0.5 * z_max * (1.0 - np.cos(np.pi * (np.arange(400) + 0.5) / 400))
    x = np.sqrt(z)
    return np.polynomial.polynomial.polyfit(z, np.arctan(x) / x, degree)[::-1].copy()  # highest power first


#: Horner coefficients (highest power of x^2 first) of atan(x) / x on |x| <= tan(pi/8)
ATAN_COEFFS = _atan_coefficients()
#: an edge coordinate closer than this to a whole number makes :func:`ring_pixel` use the exact arctangent
EDGE_GUARD = 1e-9


@numba.njit(cache=True, inline="always")
def _atan_unit(t: float, coeffs) -> float:
    """atan(t) for 0 <= t <= 1."""
    off = 0.0
    if t > _TAN_PI_8:
        t = (t - 1.0) / (t + 1.0)
        off = 0.25 * math.pi
    z = t * t
    p = coeffs[0]
    for i in range(1, coeffs.shape[0]):
        p = p * z + coeffs[i]
    return off + t * p


@numba.njit(cache=True)
def atan2_fast(y: float, x: float, coeffs) -> float:
    """atan2(y, x) in (-pi, pi], radians, to 2.2e-16 of it plus rounding (``coeffs`` = :data:`ATAN_COEFFS`)."""
    ax, ay = abs(x), abs(y)
    if ax == 0.0 and ay == 0.0:
        return 0.0
    if ay <= ax:
        a = _atan_unit(ay / ax, coeffs)
    else:
        a = 0.5 * math.pi - _atan_unit(ax / ay, coeffs)
    if x < 0.0:
        a = math.pi - a
    return -a if y < 0.0 else a


@numba.njit(cache=True, inline="always")
def _near_whole(v: float) -> bool:
    f = v - math.floor(v)
    return f < EDGE_GUARD or f > 1.0 - EDGE_GUARD


@numba.njit(cache=True)
def _ring_pixel(z: float, sth: float, phi: float, nside: int) -> tuple[int, bool]:
    """(RING pixel, an edge coordinate is within EDGE_GUARD of a whole number) of (cos theta, sin theta, phi)."""
    za = abs(z)
    tt = phi * (2.0 / math.pi)
    tt = tt - 4.0 * math.floor(tt * 0.25)  # in [0, 4)
    if tt >= 4.0:
        tt = 0.0
    if za <= 2.0 / 3.0:
        nl4 = 4 * nside
        t1 = nside * (0.5 + tt)
        t2 = nside * z * 0.75
        near = _near_whole(t1 - t2) or _near_whole(t1 + t2)
        jp = int(math.floor(t1 - t2))
        jm = int(math.floor(t1 + t2))
        ir = nside + 1 + jp - jm
        kshift = 1 - (ir & 1)
        ip = (jp + jm - nside + kshift + 1) // 2
        ip = ip % nl4
        return 2 * nside * (nside - 1) + (ir - 1) * nl4 + ip, near
    ntt = int(math.floor(tt))
    if ntt >= 4:
        ntt = 3
    tp = tt - ntt
    if za < 0.99:
        tmp = nside * math.sqrt(3.0 * (1.0 - za))
    else:
        tmp = nside * sth / math.sqrt((1.0 + za) / 3.0)
    near = _near_whole(tt) or _near_whole(tp * tmp) or _near_whole((1.0 - tp) * tmp)
    jp = int(math.floor(tp * tmp))
    jm = int(math.floor((1.0 - tp) * tmp))
    ir = jp + jm + 1
    near = near or _near_whole(tt * ir)
    ip = int(math.floor(tt * ir))
    ip = ip % (4 * ir)
    if z > 0.0:
        return 2 * ir * (ir - 1) + ip, near
    return 12 * nside * nside - 2 * ir * (ir + 1) + ip, near


@numba.njit(cache=True)
def ring_pixel(z: float, sth: float, sin_phi: float, cos_phi: float, nside: int, coeffs) -> int:
    """HEALPix RING pixel of the direction with cos theta = z, sin theta = sth and phi = atan2(sin_phi, cos_phi).

    ``sin_phi``, ``cos_phi`` need only be proportional to sin phi, cos phi (any positive factor).
    """
    phi = atan2_fast(sin_phi, cos_phi, coeffs)
    if phi < 0.0:
        phi += 2.0 * math.pi
    pix, near = _ring_pixel(z, sth, phi, nside)
    if near:
        phi = math.atan2(sin_phi, cos_phi)
        if phi < 0.0:
            phi += 2.0 * math.pi
        pix, near = _ring_pixel(z, sth, phi, nside)
    return pix


@numba.njit(cache=True, inline="always")
def lagrange6(t: float, w) -> None:
    """Weights w[0..5] of the 6-point Lagrange interpolation at t in [0, 1) between nodes -2, -1, 0, 1, 2, 3."""
    a, b, c, d, e, f = t + 2.0, t + 1.0, t, t - 1.0, t - 2.0, t - 3.0
    w[0] = -(b * c * d * e * f) / 120.0
    w[1] = (a * c * d * e * f) / 24.0
    w[2] = -(a * b * d * e * f) / 12.0
    w[3] = (a * b * c * e * f) / 12.0
    w[4] = -(a * b * c * d * f) / 24.0
    w[5] = (a * b * c * d * e) / 120.0


@numba.njit(cache=True, parallel=True)
def bin_circle_pieces(pieces, piece_abq, lane_split, steps_c, steps_s, d_omega, fine, n_fine, nside, polarized,
                      coeffs, acc, stats) -> None:
    """Pointing, pixel, cos/sin 2psi, resampled values and sums of the samples of time-line pieces, in two lanes.

    Parameters
    ----------
    pieces : int64 (P, 4)
        Per piece: period index into ``fine``, first and end sample k (lo <= k < hi), and lo - B
        (B the piece's grid start, the index into ``steps_*``).
    piece_abq : float64 (P, D, 2, 4)
        The detectors' quaternions (A', B') of each piece: q_k = steps_c[j] A' + steps_s[j] B'.
        Rows 0 and 1 of the last-but-one axis; the spin phase of the piece's first sample and its step
        are ``pieces`` index + ``d_omega``: see ``omega0`` below.
    lane_split : int
        Pieces [0, lane_split) are summed in lane 0, the rest in lane 1 (fixed: the bits do not depend
        on the threads).
    steps_c, steps_s : float64 (PIECE,)
        cos, sin of j pi / nu.
    d_omega : float64 (P + 1,)
        d_omega[P] is the phase step 2 pi / nu between samples, radians; d_omega[p] the spin phase
        (radians, [0, 2 pi)) of piece p's first sample.
    fine : float64 (n_per, D, R, n_fine + 5)
        Each period's circles on n_fine uniform phases, node i at index i + 2 (two before, three after, wrapped).
    acc : float64 (2, npix, K)
        Per lane and pixel: per detector d, at d (1 + R), hits then the R values summed; if ``polarized``, at
        D (1 + R): sum c, s, c^2, c s, s^2, then per region r sum g c, g s.
    stats : float64 (2, D, R, 4)
        Per lane: min, max, sum, sum of squares of each detector's and region's values.
    """
    n_det, n_reg = piece_abq.shape[1], fine.shape[2]
    pol0 = n_det * (1 + n_reg)
    scale = n_fine / (2.0 * math.pi)
    step = d_omega[pieces.shape[0]]
    for lane in numba.prange(2):
        lo_piece = 0 if lane == 0 else lane_split
        hi_piece = lane_split if lane == 0 else pieces.shape[0]
        w = np.empty(6)
        st = stats[lane]
        a = acc[lane]
        for pc in range(lo_piece, hi_piece):
            per, k_lo, k_hi, j0 = pieces[pc, 0], pieces[pc, 1], pieces[pc, 2], pieces[pc, 3]
            omega0 = d_omega[pc]
            for k in range(k_lo, k_hi):
                j = j0 + (k - k_lo)
                cj, sj = steps_c[j], steps_s[j]
                x = (omega0 + (k - k_lo) * step) * scale
                i0 = math.floor(x)
                lagrange6(x - i0, w)
                i = int(i0) % n_fine
                for d in range(n_det):
                    qw = cj * piece_abq[pc, d, 0, 0] + sj * piece_abq[pc, d, 1, 0]
                    qx = cj * piece_abq[pc, d, 0, 1] + sj * piece_abq[pc, d, 1, 1]
                    qy = cj * piece_abq[pc, d, 0, 2] + sj * piece_abq[pc, d, 1, 2]
                    qz = cj * piece_abq[pc, d, 0, 3] + sj * piece_abq[pc, d, 1, 3]
                    r1 = qw * qw + qz * qz
                    r2 = qx * qx + qy * qy
                    norm = r1 + r2
                    z = (r1 - r2) / norm
                    sth = 2.0 * math.sqrt(r1 * r2) / norm
                    pix = ring_pixel(z, sth, qz * qy - qw * qx, qw * qy + qz * qx, nside, coeffs)
                    base = d * (1 + n_reg)
                    a[pix, base] += 1.0
                    if polarized:
                        u = qw * qy - qz * qx
                        v = qw * qx + qz * qy
                        uv = u * u + v * v
                        if uv > 0.0:
                            c2 = (u * u - v * v) / uv
                            s2 = 2.0 * u * v / uv
                        else:  # on a pole of the map frame: one of the two arctangents is atan2(0, 0) = 0
                            psi = math.atan2(qz, qw) if r2 == 0.0 else math.atan2(qx, qy)
                            c2, s2 = math.cos(2.0 * psi), math.sin(2.0 * psi)
                        a[pix, pol0] += c2
                        a[pix, pol0 + 1] += s2
                        a[pix, pol0 + 2] += c2 * c2
                        a[pix, pol0 + 3] += c2 * s2
                        a[pix, pol0 + 4] += s2 * s2
                    for r in range(n_reg):
                        g = (w[0] * fine[per, d, r, i] + w[1] * fine[per, d, r, i + 1]
                             + w[2] * fine[per, d, r, i + 2] + w[3] * fine[per, d, r, i + 3]
                             + w[4] * fine[per, d, r, i + 4] + w[5] * fine[per, d, r, i + 5])
                        a[pix, base + 1 + r] += g
                        if polarized:
                            a[pix, pol0 + 5 + 2 * r] += g * c2
                            a[pix, pol0 + 6 + 2 * r] += g * s2
                        if g < st[d, r, 0]:
                            st[d, r, 0] = g
                        if g > st[d, r, 1]:
                            st[d, r, 1] = g
                        st[d, r, 2] += g
                        st[d, r, 3] += g * g
