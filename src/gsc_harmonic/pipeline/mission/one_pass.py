"""One-pass bin stage of maps-only resampled circles whose phases never repeat: pointing, values and sums per sample.

Where the spin axis is held but the sample phases never repeat (32.5123 Hz; periods that are not whole
spins), and neither TOD nor pointing is written, the time line itself is never needed: each sample's
pixel, cos 2psi, sin 2psi and resampled value go straight into the sums.  This module does it in one
compiled pass (:func:`~.one_pass_kernels.bin_circle_pieces`, numba), instead of the pointing,
interpolate and bin stages' arrays (every sample's pointing, pixel and value written to memory and
read back: 118 ns per sample on the project's 2-core machine before, 25-26 with this pass, both
measured by ``validate/benchmark_resampled_circles.py`` at 60 days; docs/mission.md).

**Values.**  Each period's held circle (:func:`~.interpolate.held_circles`, N = ``n_phase`` phases,
band limit lmax_r per region) is brought to a grid of :data:`FINE_FACTOR` N phases by zero-padded FFT
(exact band-limited interpolation, to rounding), then read at each sample's spin phase by 6-point
Lagrange interpolation.  Its error on a band-limited g is at most
max |prod_{j=-2}^{3} (t - j)| / 6! (lmax h)^6 sum_m |c_m| <= 4.9e-3 (2 pi / 32)^6 sqrt(2 lmax + 1) max |g|
(h = 2 pi / (16 N), N >= 2 lmax + 1): 7.6e-6 of the circle's peak at lmax = 383, 1.7e-5 at lmax = 2000,
within the stated 1e-4 of the region's peak (``circle_resampling``), which ``tests/test_one_pass.py``
checks against the brute-force maps.

**Pointing.**  Each sample's quaternion is the time line's, q = cos(omega/2) A + sin(omega/2) B, with
the pieces' angle addition of :class:`~gsc_harmonic.scan.phase_pieces.HalfPhase` (the same A', B',
steps and products); pixel and cos/sin 2psi come from q directly (:mod:`.one_pass_kernels`): the
same angles as the brute force's to rounding, the same pixel wherever a sample is not within ~1e-15
of a pixel boundary (tests compare the hits exactly).

**Bits.**  The pieces are dealt to fixed lanes (:func:`n_lanes`: 2 to 8, equal shares of the samples),
each summed on its own (on the mission's worker threads, which take the lanes as they come free: the
kernel releases the GIL) and added in lane order, so the sums do not depend on the threads
(``engine.nthreads``), as in :func:`gsc_harmonic.maps.pol_binning.bin_pol_streams`.
"""
from __future__ import annotations

import math
from concurrent.futures import Executor

import ducc0
import numpy as np
from numpy.typing import NDArray

from ...scan.phase_pieces import pieces as piece_grid
from ...scan.planck import PlanckScan
from .binning import Increment
from .chunking import ChunkPlan
from .circle_resampling import ONE_PASS_METHOD
from .one_pass_kernels import bin_circle_pieces

__all__ = ["FINE_FACTOR", "LANE_BYTES", "MAX_LANES", "ONE_PASS_METHOD", "fine_circles", "n_lanes",
           "one_pass_bytes", "one_pass_increment"]

#: the fine phase grid has FINE_FACTOR times the circle's N phases
FINE_FACTOR = 16
#: most lanes of sums of a chunk (:func:`n_lanes`)
MAX_LANES = 8
#: at most this many bytes of lanes (one lane = 8 npix K bytes: 1.9 MB at nside 32, two detectors, three regions)
LANE_BYTES = 64 << 20
#: periods whose fine circles are held at once (bounds the grid's memory: 16 x 2 x 3 x 12288 x 8 B = 9 MiB)
_GROUP = 16


def fine_circles(circles: NDArray[np.float64], lmax: NDArray[np.int64], factor: int = FINE_FACTOR,
                 nthreads: int = 1, out: NDArray[np.float64] | None = None,
                 work: NDArray[np.complex128] | None = None) -> NDArray[np.float64]:
    """Circles (..., N) at ``factor`` N uniform phases, each band-limited at its ``lmax`` (broadcast on ``...``).

    Point i of the result is at omega = 2 pi (i - 2) / (factor N) for i = 0 ... factor N + 4: the grid
    wrapped by two points before and three after, the 6-point Lagrange stencil's reach
    (:func:`~.one_pass_kernels.lagrange_stencils`).  Modes |m| > lmax are dropped, as in
    :func:`~.circle_resampling.circle_coefficients` (lmax <= (N - 1) / 2, so the Nyquist mode of an
    even N is never kept).  ``out`` (..., factor N + 5), any strides, is filled and returned if given;
    ``work`` (..., factor N / 2 + 1), complex, zero beyond each row's lmax, holds the padded spectrum (kept
    by a caller that transforms many batches: only modes <= lmax are written, so its zeros stay).
    """
    circles = np.asarray(circles, dtype=np.float64)
    n = circles.shape[-1]
    m_fine = int(factor) * n
    axis = (circles.ndim - 1,)
    lm = np.broadcast_to(np.asarray(lmax, dtype=np.int64), circles.shape[:-1])
    if int(lm.max(initial=0)) > (n - 1) // 2:
        raise ValueError(f"fine_circles: {n} phases cannot hold |m| <= {int(lm.max())}")
    spec = ducc0.fft.r2c(circles, axes=axis, forward=True, inorm=2, nthreads=int(nthreads))
    padded = np.zeros(circles.shape[:-1] + (m_fine // 2 + 1,), dtype=np.complex128) if work is None else work
    for top in np.unique(lm):  # |m| <= lmax only
        sel = lm == top
        padded[sel, :top + 1] = spec[sel, :top + 1]
    if out is None:
        out = np.empty(circles.shape[:-1] + (m_fine + 5,))
    ducc0.fft.c2r(padded, axes=axis, lastsize=m_fine, forward=False, inorm=0, out=out[..., 2:m_fine + 2],
                  nthreads=int(nthreads))
    out[..., :2] = out[..., m_fine:m_fine + 2]
    out[..., m_fine + 2:] = out[..., 2:5]
    return out


def _pieces(scan: PlanckScan, plan: ChunkPlan, periods: range, n_lane: int = 1):
    """The pieces of ``periods`` cut into ``n_lane`` equal shares of samples: rows, (A', B'), phases, lane bounds.

    Rows are (index into ``periods``, lo, hi, j0) of the samples lo <= k < hi of one grid piece
    (:func:`~gsc_harmonic.scan.phase_pieces.pieces`), with j0 their offset into
    :attr:`~gsc_harmonic.scan.phase_pieces.HalfPhase.kernel_table` and the detectors' (A', B'), both of
    :meth:`~gsc_harmonic.scan.phase_pieces.HalfPhase.held_piece` (the time line's own), and the spin phase
    of sample lo.  A piece that a lane boundary (sample k0 + round(i n / n_lane)) falls in is cut there into
    two rows with the same (A', B'), so the pointing keeps its bits; lane i is rows bounds[i] <= row <
    bounds[i + 1].
    """
    half = scan._half
    rows, abq = [], []
    ab = [scan.period_quaternions(np.asarray(periods), d) for d in plan.detectors]
    k0, k1 = int(plan.first[periods.start]), int(plan.first[periods.stop])
    cuts = [k0 + int(round(i * (k1 - k0) / n_lane)) for i in range(1, n_lane)]
    bounds = [0]
    for i, p in enumerate(periods):
        for lo, hi in piece_grid(int(plan.first[p]), int(plan.first[p + 1])):
            while len(bounds) < n_lane and lo <= cuts[len(bounds) - 1] < hi:
                cut = cuts[len(bounds) - 1]
                if cut > lo:
                    _append_row(half, ab, i, lo, cut, rows, abq)
                    lo = cut
                bounds.append(len(rows))
            _append_row(half, ab, i, lo, hi, rows, abq)
    while len(bounds) < n_lane:  # boundaries at the very end (fewer samples than lanes)
        bounds.append(len(rows))
    bounds.append(len(rows))
    rows = np.asarray(rows, dtype=np.int64).reshape(-1, 4)
    return rows, np.asarray(abq, dtype=np.float64), scan.spin_phase(rows[:, 1]), np.asarray(bounds, dtype=np.int64)


def _append_row(half, ab, i: int, lo: int, hi: int, rows: list, abq: list) -> None:
    """Row (i, lo, hi, j0) and the detectors' (A', B') of samples lo <= k < hi of one piece (``HalfPhase.held_piece``).

    j0 depends on lo and hi alone, so every detector's is the first's."""
    held = [half.held_piece(lo, hi, a[i], b[i]) for a, b in ab]
    rows.append((i, lo, hi, held[0][0]))
    abq.append([(qa, qb) for _, qa, qb in held])


def n_lanes(npix: int, k_cols: int) -> int:
    """Lanes of sums of a one-pass mission: up to :data:`MAX_LANES`, together at most :data:`LANE_BYTES`, at least 2.

    More lanes than threads let the threads share the work as they come free (a thread held up by the
    machine no longer holds up the chunk); the count depends on the maps' size only, never on the threads.
    """
    return int(max(2, min(MAX_LANES, LANE_BYTES // (8 * int(npix) * int(k_cols)))))


def one_pass_bytes(npix: int, n_det: int, n_reg: int, n_phase: int, chunk_periods: int, polarized: bool) -> int:
    """Bytes of the arrays :func:`one_pass_increment` holds for a chunk (the memory check's "binning scratch").

    The lanes of sums (:func:`n_lanes` x npix x K float64) and the summed lanes, the chunk's held circles
    (n_reg x n_det x chunk_periods x N), a group's fine grids (float64) and padded spectra (complex128).
    """
    k_cols = n_det * (1 + n_reg) + (5 + 2 * n_reg if polarized else 0)
    n_fine = FINE_FACTOR * int(n_phase)
    lanes = (n_lanes(npix, k_cols) + 1) * int(npix) * k_cols * 8
    circles = n_reg * n_det * int(chunk_periods) * int(n_phase) * 8
    group = min(_GROUP, int(chunk_periods)) * n_det * n_reg
    return int(lanes + circles + group * ((n_fine + 5) * 8 + (n_fine // 2 + 1) * 16))


def one_pass_increment(plan: ChunkPlan, scan: PlanckScan, circles: NDArray[np.float64], lmax: NDArray[np.int64],
                       c: int, nthreads: int = 1, workers: Executor | None = None) -> Increment:
    """What chunk c adds to the running state, from its held circles (n_reg, n_det, n_per, N), K.

    ``lmax`` (n_reg,): each region's band limit.  ``nthreads``: the FFTs' threads; ``workers``: threads
    for the lanes of sums (:func:`n_lanes`; the compiled pass releases the GIL).  The bits depend on neither.
    The same :class:`~.binning.Increment` as :func:`~.binning.bin_chunk` of the resampled time line
    (weight 1), to the resampling's accuracy.
    """
    n_reg, n_det, n_per, _ = circles.shape
    p0, p1 = plan.periods(c)
    if n_per != p1 - p0 or n_det != plan.n_det:
        raise ValueError(f"one_pass_increment: circles {circles.shape} do not match chunk {c} "
                         f"({plan.n_det} detectors, {p1 - p0} periods)")
    k_cols = n_det * (1 + n_reg) + (5 + 2 * n_reg if plan.polarized else 0)
    n_lane = n_lanes(plan.npix, k_cols)
    acc = np.zeros((n_lane, plan.npix, k_cols))
    stats = np.zeros((n_lane, n_det, n_reg, 4))
    stats[..., 0], stats[..., 1] = np.inf, -np.inf
    steps_c, steps_s = scan._half.kernel_table  # the time line's half-phase table or steps
    step = 2.0 * math.pi / scan.samples_per_spin_float
    n_fine = FINE_FACTOR * circles.shape[-1]
    # (n_reg, n_det, g, N) -> (g, n_det, 16 N + 5, n_reg): the regions of one stencil side by side
    group = min(_GROUP, p1 - p0)
    fine_all = np.empty((group, n_det, n_fine + 5, n_reg))
    work = np.zeros((group, n_det, n_reg, n_fine // 2 + 1), dtype=np.complex128)
    for g0 in range(p0, p1, _GROUP):
        g1 = min(g0 + _GROUP, p1)
        fine = fine_all[:g1 - g0]
        fine_circles(circles[:, :, g0 - p0:g1 - p0].transpose(2, 1, 0, 3), lmax[None, None, :], nthreads=nthreads,
                     out=fine.transpose(0, 1, 3, 2), work=work[:g1 - g0])
        rows, abq, omega, bounds = _pieces(scan, plan, range(g0, g1), n_lane)
        if not (np.all(np.isfinite(abq)) and np.all(np.isfinite(omega))):  # the kernel indexes maps by pixel
            raise ValueError(f"one_pass_increment: periods {g0}..{g1 - 1} have non-finite pointing quaternions")

        def lane(i: int) -> None:
            bin_circle_pieces(rows, abq, int(bounds[i]), int(bounds[i + 1]), steps_c, steps_s, omega, step, fine,
                              n_fine, int(plan.nside), bool(plan.polarized), acc[i], stats[i])

        if workers is None:
            for i in range(n_lane):
                lane(i)
        else:
            for fut in [workers.submit(lane, i) for i in range(n_lane)]:
                fut.result()
    total = acc[0].copy()
    for part in acc[1:]:  # in lane order: the same bits on any number of threads
        total += part
    hits = np.empty((n_det, plan.npix), dtype=np.int64)
    sums = np.empty((n_det, n_reg, plan.npix))
    for d in range(n_det):
        base = d * (1 + n_reg)
        hits[d] = np.rint(total[:, base]).astype(np.int64)
        sums[d] = total[:, base + 1:base + 1 + n_reg].T
    out_stats = np.empty((n_det, n_reg, 4))
    out_stats[..., 0] = stats[..., 0].min(0)
    out_stats[..., 1] = stats[..., 1].max(0)
    out_stats[..., 2:] = stats[0, ..., 2:]
    for part in stats[1:]:
        out_stats[..., 2:] += part[..., 2:]
    if not plan.polarized:
        return Increment(sums, hits, out_stats)
    pol0 = n_det * (1 + n_reg)
    ata = np.empty((6, plan.npix))
    ata[0] = hits.sum(0)
    ata[1:] = total[:, pol0:pol0 + 5].T
    atd = np.empty((n_reg, 3, plan.npix))
    atd[:, 0] = sums.sum(0)
    atd[:, 1] = total[:, pol0 + 5::2].T
    atd[:, 2] = total[:, pol0 + 6::2].T
    return Increment(sums, hits, out_stats, ata, atd)
