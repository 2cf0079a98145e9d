"""A chunk from start to increment: pointing -> interpolate -> bin (with the next pointing prefetched, optionally),
or held circles -> one pass (:mod:`.one_pass`)."""
from __future__ import annotations

import time
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass
from typing import Iterator, Sequence

import numpy as np
from numpy.typing import NDArray

from ...config import MissionConfig
from ...convolve.harmonic import HarmonicEngine
from .binning import bin_chunk
from .chunking import ChunkPlan
from .interpolate import held_circles, interpolate_chunk, interpolate_circles
from .one_pass import one_pass_increment
from .pointing import ChunkPointing

__all__ = ["Chunk", "ChunkComputer"]


@dataclass
class Chunk:
    """What one chunk adds to the running state, and what it writes (what an MPI rank sends to rank 0).

    ``sig`` (per detector, region -> K), ``ptg`` and ``pix`` are None when
    the options do not write them; ``times`` are the seconds of the pointing,
    interpolation and binning stages; ``pol_ata``, ``pol_atd`` a polarized chunk's
    I, Q, U normal equations (:class:`~.binning.Increment`), else None.
    """

    sums: NDArray[np.float64]
    hits: NDArray[np.int64]
    stats: NDArray[np.float64]
    computed: int
    sig: list[dict[str, NDArray]] | None
    ptg: NDArray[np.float64] | None
    pix: NDArray[np.int64] | None
    times: tuple[float, float, float] = (0.0, 0.0, 0.0)
    pol_ata: NDArray[np.float64] | None = None
    pol_atd: NDArray[np.float64] | None = None


class ChunkComputer:
    """Runs the pointing, interpolate and bin stages over a list of chunks.

    Parameters
    ----------
    pointing : ChunkPointing
    engine : HarmonicEngine
        Built once; its interpolators serve every chunk.
    plan : ChunkPlan
    options : MissionConfig
        ``write_tod`` / ``write_pointing``: what a chunk keeps for the writer.
    workers : Executor, optional
        Threads for the binning.
    prefetch : bool
        Generate the next chunk's pointing on a background thread during this
        chunk's interpolation (the results are the same either way).
    """

    def __init__(self, pointing: ChunkPointing, engine: HarmonicEngine, plan: ChunkPlan, options: MissionConfig,
                 workers: Executor | None = None, prefetch: bool = False) -> None:
        self.pointing, self.engine, self.plan, self.options = pointing, engine, plan, options
        self.regions = [r.name for r in engine.regions]
        self.workers, self.prefetch = workers, bool(prefetch)

    def chunk(self, c: int, ptg: NDArray[np.float64], pix: NDArray[np.int64]) -> Chunk:
        """Interpolate and bin chunk c at its pointing ``ptg`` and pixels ``pix``."""
        t1 = time.perf_counter()
        sig = (interpolate_chunk(self.engine, ptg, self.plan.n_det) if self.plan.circles is None else
               interpolate_circles(self.engine, self.pointing.scan, self.plan, c, self.pointing.nthreads))
        t2 = time.perf_counter()
        inc = bin_chunk(self.plan, c, pix, sig, self.regions, self.workers, psi=ptg[:, 2])
        t3 = time.perf_counter()
        keep = self.options.write_pointing
        return Chunk(inc.sums, inc.hits, inc.stats, computed=self.plan.interpolated(c),
                     sig=sig if self.options.write_tod else None, ptg=ptg if keep else None,
                     pix=pix if keep else None, times=(0.0, t2 - t1, t3 - t2), pol_ata=inc.pol_ata,
                     pol_atd=inc.pol_atd)

    def one_pass(self, c: int) -> Chunk:
        """Chunk c of a one-pass plan (``ChunkPlan.one_pass``): held circles, then pointing, values and sums at once."""
        t1 = time.perf_counter()
        circles = held_circles(self.engine, self.pointing.scan, self.plan, c)
        t2 = time.perf_counter()
        lmax = np.array([int(s.lmax) for s in self.engine.settings], dtype=np.int64)
        inc = one_pass_increment(self.plan, self.pointing.scan, circles, lmax, c, self.pointing.nthreads, self.workers)
        t3 = time.perf_counter()
        return Chunk(inc.sums, inc.hits, inc.stats, computed=self.plan.interpolated(c), sig=None, ptg=None, pix=None,
                     times=(0.0, t2 - t1, t3 - t2), pol_ata=inc.pol_ata, pol_atd=inc.pol_atd)

    def run(self, chunks: Sequence[int]) -> Iterator[tuple[int, Chunk]]:
        """(c, Chunk) for ``chunks``, in order."""
        if self.plan.one_pass:  # no pointing stage: the one pass computes each sample's own
            for c in chunks:
                yield c, self.one_pass(c)
            return
        pool = ThreadPoolExecutor(max_workers=1) if self.prefetch else None
        pending = None
        try:
            for idx, c in enumerate(chunks):
                t0 = time.perf_counter()
                ptg, pix = pending.result() if pending is not None else self.pointing(c, idx % 2)
                pending = (pool.submit(self.pointing, chunks[idx + 1], (idx + 1) % 2)
                           if (pool is not None and idx + 1 < len(chunks)) else None)
                t1 = time.perf_counter()
                out = self.chunk(c, ptg, pix)
                out.times = (t1 - t0, *out.times[1:])
                yield c, out
        finally:
            if pool is not None:
                pool.shutdown(wait=True, cancel_futures=True)
