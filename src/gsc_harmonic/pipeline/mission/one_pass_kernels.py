"""Compiled (numba) kernels of the one-pass bin stage: cos/sin 2psi, Lagrange weights, sums.

Scalar arithmetic only; :mod:`.one_pass` prepares their inputs and reads their sums.  Every
convention is the project's: the quaternion q = (w, x, y, z) of a pointing (theta, phi, psi) is
that of :mod:`gsc_harmonic.scan.quaternions` (R = R_z(phi) R_y(theta) R_z(psi)), with
(docs/conventions.md, "Fast pointing")

* cos theta = (w^2 + z^2 - x^2 - y^2) / |q|^2;
* e^{i phi} proportional to (w + i z)(y - i x), since phi = atan2(z, w) - atan2(x, y);
* e^{i psi} proportional to (w + i z)(y + i x), since psi = atan2(z, w) + atan2(x, y),

so cos 2psi and sin 2psi need no trigonometric function, and phi one arctangent.  The arctangent
(:func:`~gsc_harmonic.scan.pointing_kernels.atan2_fast`) and the HEALPix RING pixel
(:func:`~gsc_harmonic.scan.pointing_kernels.ring_pixel`) are the time line's own, from
:mod:`gsc_harmonic.scan.pointing_kernels`, checked against libm and ``healpy.ang2pix`` in
``tests/test_one_pass.py``.

The per-sample functions are branch-free so that their loops vectorise, and every kernel is compiled
with ``error_model="numpy"`` (a zero-divisor check per division stops the vectoriser).
"""
from __future__ import annotations

import math

import numba
import numpy as np

from ...maps.pixel_sums import stats_update
from ...scan.pointing_kernels import ring_pixel

__all__ = ["BLOCK", "lagrange_stencils", "stencil_values", "bin_circle_pieces"]

#: samples per block of :func:`bin_circle_pieces`: its per-sample temporaries (~100 bytes each) stay in L1
BLOCK = 256


@numba.njit(cache=True, inline="always", error_model="numpy")
def _block_pointing(n, j0, steps_c, steps_s, ab, nside, pix, c2, s2, pole) -> None:
    """Pixels and cos/sin 2psi of n samples whose steps start at j0, quaternions (A', B') = ab (2, 4).

    Branch-free, so it vectorises; ``pole[k]`` flags the samples on a pole of the map frame, whose
    psi needs the exact arctangent (:func:`bin_circle_pieces` redoes them).
    """
    aw, ax, ay, az = ab[0, 0], ab[0, 1], ab[0, 2], ab[0, 3]
    bw, bx, by, bz = ab[1, 0], ab[1, 1], ab[1, 2], ab[1, 3]
    for k in range(n):
        cj, sj = steps_c[j0 + k], steps_s[j0 + k]
        qw = cj * aw + sj * bw
        qx = cj * ax + sj * bx
        qy = cj * ay + sj * by
        qz = cj * az + sj * bz
        r1 = qw * qw + qz * qz
        r2 = qx * qx + qy * qy
        pix[k] = ring_pixel(r1, r2, qz * qy - qw * qx, qw * qy + qz * qx, nside)
        u = qw * qy - qz * qx
        v = qw * qx + qz * qy
        uv = u * u + v * v
        inv = 1.0 / uv if uv > 0.0 else 0.0
        c2[k] = (u * u - v * v) * inv
        s2[k] = 2.0 * u * v * inv
        pole[k] = uv == 0.0


@numba.njit(cache=True, inline="always", error_model="numpy")
def lagrange_stencils(n, omega_first, d_omega, scale, n_fine, wts, idx) -> None:
    """6-point Lagrange stencils of n samples at phases omega_first + k d_omega (radians), grid of n_fine per 2 pi.

    x = omega scale (``scale`` = n_fine / 2 pi), i0 = floor(x), t = x - i0: wts[:, k] are the weights of
    nodes i0 - 2 ... i0 + 3 at t (exact for polynomials of degree <= 5), idx[k] = i0 mod n_fine, the index
    of node i0 - 2 in a grid padded by two nodes before (:func:`~.one_pass.fine_circles`).
    """
    for k in range(n):
        x = (omega_first + k * d_omega) * scale
        i0 = math.floor(x)
        t = x - i0
        a, b, c, d, e, f = t + 2.0, t + 1.0, t, t - 1.0, t - 2.0, t - 3.0
        wts[0, k] = -(b * c * d * e * f) / 120.0
        wts[1, k] = (a * c * d * e * f) / 24.0
        wts[2, k] = -(a * b * d * e * f) / 12.0
        wts[3, k] = (a * b * c * e * f) / 12.0
        wts[4, k] = -(a * b * c * d * f) / 24.0
        wts[5, k] = (a * b * c * d * e) / 120.0
        idx[k] = int(i0 - n_fine * math.floor(i0 / n_fine))  # i0 mod n_fine without an integer division


@numba.njit(cache=True, inline="always", error_model="numpy")
def stencil_values(n, fd, wts, idx, out) -> None:
    """Circles fd (n_fine + 5, R) at n samples: out[r, k] = sum_q wts[q, k] fd[idx[k] + q, r]."""
    n_reg = fd.shape[1]
    for k in range(n):
        i = idx[k]
        w0, w1, w2, w3, w4, w5 = wts[0, k], wts[1, k], wts[2, k], wts[3, k], wts[4, k], wts[5, k]
        for r in range(n_reg):
            out[r, k] = (w0 * fd[i, r] + w1 * fd[i + 1, r] + w2 * fd[i + 2, r] + w3 * fd[i + 3, r]
                         + w4 * fd[i + 4, r] + w5 * fd[i + 5, r])


@numba.njit(cache=True, error_model="numpy")
def _pole_cos_sin(cj, sj, ab):
    """cos 2psi, sin 2psi of a sample on a pole of the map frame, psi = atan2(z, w) + atan2(x, y) exactly."""
    qw = cj * ab[0, 0] + sj * ab[1, 0]
    qx = cj * ab[0, 1] + sj * ab[1, 1]
    qy = cj * ab[0, 2] + sj * ab[1, 2]
    qz = cj * ab[0, 3] + sj * ab[1, 3]
    psi = math.atan2(qz, qw) + math.atan2(qx, qy)
    return math.cos(2.0 * psi), math.sin(2.0 * psi)


@numba.njit(cache=True, nogil=True, error_model="numpy")
def bin_circle_pieces(pieces, piece_abq, lo_piece, hi_piece, steps_c, steps_s, omega0, d_omega, fine, n_fine, nside,
                      polarized, a, st) -> None:
    """Pointing, pixel, cos/sin 2psi, resampled values and sums of the samples of pieces lo_piece ... hi_piece - 1.

    Releases the GIL: the caller sums its lanes (disjoint ``a``, ``st``) on threads of its own.

    Parameters
    ----------
    pieces : int64 (P, 4)
        Per piece: period index into ``fine``, first and end sample k (lo <= k < hi), and j0, the index
        of its first sample into ``steps_*`` (``HalfPhase.held_piece``).
    piece_abq : float64 (P, D, 2, 4)
        The detectors' quaternions (A', B') of each piece: q_k = steps_c[j] A' + steps_s[j] B'.
    lo_piece, hi_piece : int
        The pieces to sum.
    steps_c, steps_s : float64
        The half-phase table or steps (``HalfPhase.kernel_table``: cos, sin of j pi / nu when nu is not whole).
    omega0 : float64 (P,)
        Spin phase of each piece's first sample, radians in [0, 2 pi).
    d_omega : float
        Phase step 2 pi / nu between samples, radians.
    fine : float64 (n_per, D, n_fine + 5, R)
        Each period's circles on n_fine uniform phases, node i at index i + 2 (two before, three after, wrapped),
        the regions last (one stencil reads them together).
    a : float64 (npix, K)
        Per pixel: per detector d, at d (1 + R), hits then the R values summed; if ``polarized``, at
        D (1 + R): sum c, s, c^2, c s, s^2, then per region r sum g c, g s.  Added to.
    st : float64 (D, R, 4)
        Min, max, sum, sum of squares of each detector's and region's values.  Updated.
    """
    n_det, n_reg = piece_abq.shape[1], fine.shape[3]
    pol0 = n_det * (1 + n_reg)
    scale = n_fine / (2.0 * math.pi)
    wts = np.empty((6, BLOCK))
    idx = np.empty(BLOCK, dtype=np.int64)
    pix = np.empty(BLOCK, dtype=np.int64)
    c2 = np.empty(BLOCK)
    s2 = np.empty(BLOCK)
    pole = np.empty(BLOCK, dtype=np.bool_)
    g = np.empty((n_reg, BLOCK))
    for pc in range(lo_piece, hi_piece):
        per, j_piece = pieces[pc, 0], pieces[pc, 3]
        n_piece = pieces[pc, 2] - pieces[pc, 1]
        for b0 in range(0, n_piece, BLOCK):
            n = min(BLOCK, n_piece - b0)
            lagrange_stencils(n, omega0[pc] + b0 * d_omega, d_omega, scale, n_fine, wts, idx)
            for d in range(n_det):
                _block_pointing(n, j_piece + b0, steps_c, steps_s, piece_abq[pc, d], nside, pix, c2, s2, pole)
                if polarized:
                    for k in range(n):
                        if pole[k]:  # on a pole of the map frame: one of psi's arctangents is atan2(0, 0) = 0
                            c2[k], s2[k] = _pole_cos_sin(steps_c[j_piece + b0 + k], steps_s[j_piece + b0 + k],
                                                         piece_abq[pc, d])
                stencil_values(n, fine[per, d], wts, idx, g)
                base = d * (1 + n_reg)
                for k in range(n):
                    p = pix[k]
                    a[p, base] += 1.0
                    for r in range(n_reg):
                        a[p, base + 1 + r] += g[r, k]
                if polarized:
                    for k in range(n):
                        p, c, s = pix[k], c2[k], s2[k]
                        a[p, pol0] += c
                        a[p, pol0 + 1] += s
                        a[p, pol0 + 2] += c * c
                        a[p, pol0 + 3] += c * s
                        a[p, pol0 + 4] += s * s
                        for r in range(n_reg):
                            a[p, pol0 + 5 + 2 * r] += g[r, k] * c
                            a[p, pol0 + 6 + 2 * r] += g[r, k] * s
                for r in range(n_reg):
                    stats_update(n, g[r], st[d, r])
