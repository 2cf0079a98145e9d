"""Bin stage: what a chunk adds to the running maps and statistics; the running state itself.

The sums and hits are :func:`gsc_harmonic.maps.binning.bin_streams`' (a ring
sample counts ``spins_per_period`` times, a compact resampled circle's sample the
repeats of its period; a repeating time line adds the spins, or the repeats, of each
period before binning), the mean maps :func:`~gsc_harmonic.maps.binning.mean_maps`'.
A polarized mission (``ChunkPlan.polarized``) also adds the I, Q, U normal equations
of the chunk, summed over its detectors, through
:func:`gsc_harmonic.maps.pol_binning.bin_pol_streams` with the same fold and weight, at
the psi of each sample's pointing (psi_pol included); the intensity sums are made as
for an intensity-only mission (the same bits).  cos 2psi and sin 2psi are computed once
per chunk and detector (one circle per period with ring sets or a repeating time line)
and shared by the regions.
"""
from __future__ import annotations

from concurrent.futures import Executor
from dataclasses import dataclass
from typing import Callable, NamedTuple, Sequence

import numpy as np
from numpy.typing import NDArray

from ...maps.binning import bin_streams, mean_maps
from ...maps.pixel_sums import fold_with_stats, value_stats
from ...maps.pol_binning import POL_RCOND_THRESHOLD, bin_pol_streams
from ..polarization import PolMaps
from .chunking import ChunkPlan

__all__ = ["MissionState", "Increment", "bin_chunk", "stream_stats"]


class Increment(NamedTuple):
    """What one chunk adds to the running state.

    ``sums`` (n_det, n_reg, npix) K, ``hits`` (n_det, npix), ``stats`` (n_det, n_reg, 4);
    a polarized chunk's ``pol_ata`` (6, npix) and ``pol_atd`` (n_reg, 3, npix) (K), summed over
    the detectors (:func:`gsc_harmonic.maps.pol_binning.bin_pol_streams`), else None.
    """

    sums: NDArray[np.float64]
    hits: NDArray[np.int64]
    stats: NDArray[np.float64]
    pol_ata: NDArray[np.float64] | None = None
    pol_atd: NDArray[np.float64] | None = None


def stream_stats(g: NDArray, fold: tuple[int, int, int] | None, weight: int = 1
                 ) -> tuple[NDArray, tuple[float, ...]]:
    """A stream's spin fold and the (min, max, sum, sum of squares) of the time line it stands for (K, K, K, K²).

    Returns ``(folded, stats)``: ``folded`` is ``g`` with the spins of each period summed
    (:func:`~gsc_harmonic.maps.pixel_sums.fold_with_stats`, the bits of
    :func:`~gsc_harmonic.maps.binning.spin_sum`), or ``g`` itself when ``fold`` is None; ``stats``
    come from the same one compiled pass over ``g`` (:func:`~gsc_harmonic.maps.pixel_sums.value_stats`
    without a fold), and with a fold the sum is ``folded``'s (the same sum, over the values the maps
    add).  The sums count each sample ``weight`` times.
    """
    if fold is None:
        folded, (lo, hi, total, squares) = g, value_stats(g)
    else:
        folded, (lo, hi, _, squares) = fold_with_stats(g, fold)
        total = np.sum(folded)
    return folded, (float(lo), float(hi), weight * float(total), weight * float(squares))


def _run_tasks(workers: Executor | None, tasks: Sequence[tuple[Callable, tuple]]) -> None:
    """``work(*args)`` for every (work, args), on ``workers`` when there are several (each writes its own rows)."""
    if workers is None or len(tasks) <= 1:
        for work, args in tasks:
            work(*args)
    else:
        for fut in [workers.submit(work, *args) for work, args in tasks]:
            fut.result()


def bin_chunk(plan: ChunkPlan, c: int, pix: NDArray[np.int64], sig: Sequence[dict[str, NDArray]],
              regions: Sequence[str], workers: Executor | None = None, psi: NDArray[np.float64] | None = None
              ) -> Increment:
    """What chunk c adds: sums (n_det, n_reg, npix), hits (n_det, npix), stats (n_det, n_reg, 4), and I, Q, U sums.

    ``pix`` holds the chunk's pixels detector after detector, ``sig[i][region]`` the
    streams of detector i, ``psi`` (radians, psi_pol included; needed when
    ``plan.polarized``) the angles alike.  Each stream is spin-folded once (when the
    time line repeats every spin), for its statistics and its binning; without a fold,
    each detector's sums are a task beside the streams' statistics.  With ``workers``
    the folds and the binning are parallel tasks; each task's arithmetic does not
    depend on the threads.
    """
    n_det, n_reg = plan.n_det, len(regions)
    m = pix.shape[0] // n_det
    fold, weight = plan.fold(c), plan.weight
    spins = 1 if fold is None else fold[1]
    hits = np.zeros((n_det, plan.npix), dtype=np.int64)
    sums = np.zeros((n_det, n_reg, plan.npix))
    stats = np.zeros((n_det, n_reg, 4))
    if plan.polarized and psi is None:
        raise ValueError("bin_chunk: a polarized plan needs the chunk's psi")
    bins_of = []
    for i in range(n_det):
        p = pix[i * m:(i + 1) * m]
        bins_of.append(p if fold is None else p.reshape(fold)[:, 0, :].ravel())
    folded: dict[tuple[int, int], NDArray] = {}

    def fold_one(i: int, j: int) -> None:
        folded[i, j], stats[i, j] = stream_stats(sig[i][regions[j]], fold, weight)

    def bin_one(i: int) -> None:  # one compiled pass per detector (it releases the GIL)
        streams = [sig[i][r] for r in regions] if fold is None else [folded[i, j] for j in range(n_reg)]
        _, hits[i] = bin_streams(bins_of[i], streams, plan.npix, weight=weight, repeat=spins, out=sums[i])

    stat_tasks = [(fold_one, (i, j)) for i in range(n_det) for j in range(n_reg)]
    bin_tasks = [(bin_one, (i,)) for i in range(n_det)]
    if fold is None:  # the sums need no fold: they run beside the statistics
        _run_tasks(workers, bin_tasks + stat_tasks)
    else:  # the folds first, then their sums
        _run_tasks(workers, stat_tasks)
        _run_tasks(workers, bin_tasks)
    binned = []
    if plan.polarized:
        for i in range(n_det):
            q = psi[i * m:(i + 1) * m]
            binned.append((bins_of[i], q if fold is None else q.reshape(fold)[:, 0, :].ravel()))
    if not plan.polarized:
        return Increment(sums, hits, stats)
    pol_ata, pol_atd = _pol_sums(plan, binned, [[folded[i, j] for j in range(n_reg)] for i in range(n_det)],
                                 weight, spins, workers)
    return Increment(sums, hits, stats, pol_ata, pol_atd)


def _pol_sums(plan: ChunkPlan, angles: Sequence[tuple[NDArray[np.int64], NDArray[np.float64]]],
              streams: Sequence[Sequence[NDArray[np.float64]]], weight: int, spins: int,
              workers: Executor | None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The I, Q, U normal equations (6, npix), (n_reg, 3, npix) of a chunk, summed over its detectors.

    ``angles[i]`` = (pixels, psi) and ``streams[i]`` the (folded) streams that detector i bins.
    One circle per period (ring sets, a repeating time line, compact resampled circles): all detectors in one
    :func:`~gsc_harmonic.maps.pol_binning.bin_pol_streams` call, so the npix-long sums are made
    once per chunk; a time line that does not repeat: one call per detector, added (no copy of
    the long streams).
    """
    n_det = len(angles)
    one_call = plan.rings or plan.compact or plan.fold_spins is not None
    groups = [list(range(n_det))] if one_call else [[i] for i in range(n_det)]
    ata = atd = None
    for g in groups:
        cat = (lambda xs: xs[0]) if len(g) == 1 else np.concatenate
        a, d, _ = bin_pol_streams(cat([angles[i][0] for i in g]), cat([angles[i][1] for i in g]),
                                  [cat([streams[i][j] for i in g]) for j in range(len(streams[0]))], plan.npix,
                                  weight=weight, repeat=spins, workers=workers)
        ata, atd = (a, d) if ata is None else (ata + a, atd + d)
    return ata, atd


@dataclass
class MissionState:
    """Running co-added sums after ``chunks_done`` chunks (what slot ``chunks_done % 2`` of ``state/`` holds).

    A polarized mission also holds the I, Q, U normal equations over all detectors,
    ``pol_ata`` (6, npix) and ``pol_atd`` (n_reg, 3, npix) (K); None otherwise.
    """

    sums: NDArray[np.float64]    # (n_det, n_reg, npix), K
    hits: NDArray[np.int64]      # (n_det, npix)
    stats: NDArray[np.float64]   # (n_det, n_reg, 4): min, max, sum, sum of squares
    chunks_done: int = 0
    pol_ata: NDArray[np.float64] | None = None
    pol_atd: NDArray[np.float64] | None = None

    @classmethod
    def empty(cls, n_det: int, n_reg: int, npix: int, polarized: bool = False) -> "MissionState":
        stats = np.zeros((n_det, n_reg, 4))
        stats[..., 0], stats[..., 1] = np.inf, -np.inf
        pol = (np.zeros((6, npix)), np.zeros((n_reg, 3, npix))) if polarized else (None, None)
        return cls(np.zeros((n_det, n_reg, npix)), np.zeros((n_det, npix), dtype=np.int64), stats, 0, *pol)

    @property
    def polarized(self) -> bool:
        return self.pol_ata is not None

    def plus(self, sums: NDArray[np.float64], hits: NDArray[np.int64], stats: NDArray[np.float64],
             pol_ata: NDArray[np.float64] | None = None, pol_atd: NDArray[np.float64] | None = None
             ) -> "MissionState":
        """A new state: this one with one more chunk's increment (this one is left as it is)."""
        if (pol_ata is None) != (self.pol_ata is None):
            raise ValueError("MissionState.plus: a polarized state takes polarized increments, and only it")
        new = MissionState(self.sums + sums, self.hits + hits, self.stats.copy(), self.chunks_done + 1)
        new.stats[..., 0] = np.minimum(self.stats[..., 0], stats[..., 0])
        new.stats[..., 1] = np.maximum(self.stats[..., 1], stats[..., 1])
        new.stats[..., 2:] += stats[..., 2:]
        if self.pol_ata is not None:
            new.pol_ata, new.pol_atd = self.pol_ata + pol_ata, self.pol_atd + pol_atd
        return new

    def maps(self, det: int | None = None) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
        """Mean maps (n_reg, npix), UNSEEN where unobserved, and hits: one detector or all co-added."""
        sums = self.sums.sum(0) if det is None else self.sums[det]
        hits = self.hits.sum(0) if det is None else self.hits[det]
        return mean_maps(sums, hits), hits

    def pol_maps(self, regions: Sequence[str], rcond_threshold: float = POL_RCOND_THRESHOLD) -> PolMaps | None:
        """I, Q, U per region over all detectors (None for an intensity-only state)."""
        if self.pol_ata is None:
            return None
        return PolMaps.solve(regions, self.pol_ata, self.pol_atd, rcond_threshold)
