"""Spin phases of a time line, and the fixed grid of pieces the fast pointing works in.

The phase of sample k is omega_k = 2 pi r / nu, r = k mod nu, nu = f_s T_spin samples per spin
(docs/conventions.md, "Line of sight and beam frames" and "Fast pointing").  The fast pointing of
:class:`~gsc_harmonic.scan.planck.PlanckScan` needs cos(omega/2) and sin(omega/2) for every sample:

* when nu is a whole number, from a table of one spin (:attr:`HalfPhase.table`);
* otherwise piece by piece: samples B <= k < B + :data:`PIECE` with B a multiple of PIECE (a grid
  fixed from sample 0, so that any split of a range gives the same bits) have half-phase
  omega_B/2 + (k - B) pi / nu, whose cosine and sine follow from omega_B/2 and a cached table of
  the steps by angle addition, with no sine or cosine per sample.

Radians; samples are integers.
"""
from __future__ import annotations

import functools
import math
from concurrent.futures import ThreadPoolExecutor
from collections.abc import Callable, Iterator, Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = ["PIECE", "HalfPhase", "pieces", "run_each", "run_ranges", "spin_phase", "tile_into",
           "whole_number"]

#: samples per piece: the ~10 temporaries of a piece stay in cache (much faster than pieces of 2**17)
PIECE = 1 << 14


def whole_number(x: float) -> int | None:
    """``x`` as an int when it is a whole number to 1e-9 of max(1, |x|) (samples per spin or period), else None."""
    r = round(x)
    return int(r) if abs(x - r) <= 1e-9 * max(1.0, abs(x)) else None


def pieces(lo: int, hi: int) -> Iterator[tuple[int, int]]:
    """(a, b) sub-ranges of lo <= k < hi cut at the multiples of :data:`PIECE`."""
    a = int(lo)
    while a < hi:
        b = min(int(hi), a - a % PIECE + PIECE)
        yield a, b
        a = b


def run_ranges(work: Callable[[int, int], None], n: int, nthreads: int) -> None:
    """``work(lo, hi)`` over ``nthreads`` contiguous shares lo < hi of the items 0 ... n - 1, on threads.

    For compiled kernels that release the GIL (:mod:`~gsc_harmonic.scan.pointing_kernels`), each writing
    its own items: the results do not depend on the threads.
    """
    shares = min(max(1, int(nthreads)), int(n))
    bounds = [n * i // max(shares, 1) for i in range(shares + 1)]
    if shares <= 1:
        if n:
            work(0, int(n))
        return
    with ThreadPoolExecutor(max_workers=shares) as pool:
        list(pool.map(lambda i: work(bounds[i], bounds[i + 1]), range(shares)))


def run_each(work: Callable, items: Sequence, nthreads: int) -> None:
    """``work(item)`` for every item, on ``nthreads`` threads when there is more than one item
    (numpy ufuncs and ducc0 release the GIL)."""
    if nthreads <= 1 or len(items) <= 1:
        for item in items:
            work(item)
    else:
        with ThreadPoolExecutor(max_workers=nthreads) as pool:
            list(pool.map(work, items))


def tile_into(ring: NDArray, j0: int, out: NDArray) -> None:
    """Fill ``out`` (n, ...) with ``ring[(j0 + t) % len(ring)]``, t = 0 ... n - 1 (block copies)."""
    nps, n = ring.shape[0], out.shape[0]
    pos = 0
    if j0:
        pos = min(n, nps - j0)
        out[:pos] = ring[j0:j0 + pos]
    full = (n - pos) // nps
    if full:
        out[pos:pos + full * nps].reshape((full,) + ring.shape)[...] = ring
        pos += full * nps
    if pos < n:
        out[pos:] = ring[:n - pos]


def spin_phase(k: NDArray[np.int64], nu: float) -> NDArray[np.float64]:
    """omega of samples k, radians in [0, 2 pi): 2 pi r / nu with r = k mod nu.

    Parameters
    ----------
    k : array of int
        Sample indices (>= 0, below 2**53).
    nu : float
        Samples per spin, f_s T_spin.

    Exact integer arithmetic when nu is a whole number.  Otherwise r = (k - n nu_hi) - n nu_lo
    with n = floor(k / nu) and nu = nu_hi + nu_lo split so that n nu_hi is exact (Veltkamp:
    nu_hi keeps 26 bits, n < 2**27 spins): r errs by ~1e-16 nu, not by the ~1e-16 k / nu cycles
    of mod(k / nu, 1) (2.9e-9 rad four years in at 32.5 Hz).
    """
    k = np.asarray(k, dtype=np.int64)
    whole = whole_number(nu)
    if whole is not None:
        return (2.0 * np.pi / whole) * np.mod(k, whole)
    split = 134217729.0 * nu  # 2**27 + 1
    nu_hi = split - (split - nu)
    kf = k.astype(np.float64)
    n = np.floor(kf / nu)
    r = kf - n * nu_hi
    r -= n * (nu - nu_hi)
    r = np.where(r < 0.0, r + nu, r)  # n off by one where k / nu rounds across a whole number
    r = np.where(r >= nu, r - nu, r)
    return (2.0 * np.pi / nu) * r


class HalfPhase:
    """cos(omega/2), sin(omega/2) of a time line's samples, and the held-axis pointing built on them.

    :meth:`kernel_piece`, :meth:`held_piece` and :attr:`kernel_table` feed the compiled pointing
    (:mod:`~gsc_harmonic.scan.pointing_kernels`).

    Parameters
    ----------
    nu : float
        Samples per spin, f_s T_spin (a table of one spin when it is a whole number).
    """

    def __init__(self, nu: float) -> None:
        self.nu = float(nu)
        self.whole = whole_number(self.nu)

    @functools.cached_property
    def table(self) -> tuple[NDArray, NDArray] | None:
        """cos, sin of omega_j / 2 for the j < nu samples of a spin, or None when nu is not whole."""
        if self.whole is None:
            return None
        half = 0.5 * spin_phase(np.arange(self.whole), self.nu)
        return np.cos(half), np.sin(half)

    @functools.cached_property
    def steps(self) -> tuple[NDArray, NDArray]:
        """cos(j pi / nu), sin(j pi / nu), j < PIECE: the half-phase steps within a piece."""
        step = (np.pi / self.nu) * np.arange(PIECE)
        return np.cos(step), np.sin(step)

    def piece_start(self, lo: int, hi: int) -> tuple[int, float, float]:
        """(B, cos(omega_B / 2), sin(omega_B / 2)) of the grid piece B <= lo < hi <= B + PIECE."""
        start = lo - lo % PIECE
        if hi > start + PIECE:
            raise ValueError(f"HalfPhase: samples {lo}..{hi} cross a piece boundary (pieces of {PIECE})")
        half = 0.5 * float(spin_phase(np.int64(start), self.nu))
        return start, math.cos(half), math.sin(half)

    @functools.cached_property
    def kernel_table(self) -> tuple[NDArray, NDArray]:
        """cos, sin that the compiled pointing reads (:mod:`~gsc_harmonic.scan.pointing_kernels`).

        With a table (whole-number nu), the table of one spin tiled over nu + PIECE samples, so that
        every piece reads a contiguous run of it; otherwise :attr:`steps`.
        """
        tab = self.table
        if tab is None:
            return self.steps
        reps = -(-(self.whole + PIECE) // self.whole)
        return np.tile(tab[0], reps), np.tile(tab[1], reps)

    def _table_offset(self, lo: int, hi: int) -> int:
        """lo mod nu: where samples lo <= k < hi start in :attr:`kernel_table`, which holds nu + PIECE of them."""
        if not 0 <= hi - lo <= PIECE:
            raise ValueError(f"HalfPhase: samples {lo}..{hi} are more than a piece ({PIECE})")
        return int(lo) % self.whole

    def kernel_piece(self, lo: int, hi: int) -> tuple[int, float, float]:
        """(j0, ch, sh) of samples lo <= k < hi inside one grid piece, for :attr:`kernel_table` (c, s).

        cos(omega_k / 2) = c[j0 + k - lo] ch - s[j0 + k - lo] sh and sin(omega_k / 2) = c[.] sh + s[.] ch:
        with a table j0 = lo mod nu, (ch, sh) = (1, 0); otherwise the piece's start (:meth:`piece_start`).
        """
        if self.table is not None:
            return self._table_offset(lo, hi), 1.0, 0.0
        start, ch, sh = self.piece_start(lo, hi)
        return int(lo) - start, ch, sh

    def held_piece(self, lo: int, hi: int, a: NDArray, b: NDArray) -> tuple[int, NDArray, NDArray]:
        """(j0, A', B') of samples lo <= k < hi inside one grid piece, axis held with (A, B) = (a, b).

        q_k = c[j0 + k - lo] A' + s[j0 + k - lo] B' with (c, s) = :attr:`kernel_table`, which is
        q = cos(omega/2) A + sin(omega/2) B: with a table A' = A, B' = B; without one omega/2 =
        omega_B/2 + (k - B) pi / nu, so q = cos(.) A' + sin(.) B' in the step (k - B) pi / nu alone, with
        A' = c_B A + s_B B and B' = c_B B - s_B A (two multiplications and an addition per component and
        sample).
        """
        j0, ch, sh = self.kernel_piece(lo, hi)
        if self.table is not None:  # A, B themselves (not 1 A + 0 B, which turns a -0.0 into +0.0)
            return j0, a, b
        return j0, ch * a + sh * b, ch * b - sh * a
