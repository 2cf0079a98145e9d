"""``stream_mission``: the stages chunk after chunk, resumable, on one rank or many.

pointing -> interpolate -> bin (:class:`~.compute.ChunkComputer`, on every rank),
then write -> commit (:func:`~.writer.write_chunk`, :func:`~.commit.commit_chunk`,
rank 0 only, in chunk order).  The file layout and the commit order are in
``docs/file_formats.md``; the MPI protocol in :mod:`.mpi`.

SIGINT and SIGTERM are only recorded while chunks are streamed
(:func:`~.interrupts.deferred_interrupts`): rank 0 acts on them at the next chunk
boundary, after a commit and before the next chunk.  Under MPI, rank 0 ends the
run on the other ranks with a message ``(signum, error)`` (tag ``n_chunks``; ``(0,
None)`` once complete, the signal that stopped it, or its own error), which each
looks for after every chunk it sends and answers with ``None``; rank 0 drops the
chunks still on their way until then, so that no rank is left blocked
(docs/mission.md, "Interrupting a mission").
"""
from __future__ import annotations

import logging
import os
import signal
import time
from concurrent.futures import Executor, ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Generator, Iterator, Mapping

import h5py
import numpy as np
from numpy.typing import NDArray
from tqdm.auto import tqdm

from ...config import MissionConfig
from ...convolve.harmonic import HarmonicEngine
from ...scan.planck import PlanckScan
from ..polarization import PolMaps, is_polarized
from .binning import MissionState
from .chunking import ChunkPlan
from .commit import commit_chunk, complete_file
from .compute import Chunk, ChunkComputer
from .interrupts import DeferredInterrupts, MissionInterrupted, deferred_interrupts
from .layout import default_identity, open_mission_file, read_state
from .mpi import announce_start, chunks_of_rank, owner, rank_and_size, receive_chunk, wait_for_start
from .pointing import ChunkPointing
from .writer import write_chunk

log = logging.getLogger(__name__)

__all__ = ["MissionResult", "stream_mission", "TIMING_KEYS"]

#: seconds per stage, summed over the chunks (``MissionResult.timings``)
TIMING_KEYS = ("pointing_s", "interpol_s", "maps_s", "write_s", "commit_s", "wait_s")


@dataclass
class MissionResult:
    """What :func:`stream_mission` / :func:`~.run.run_mission` produced.

    ``maps`` (region -> mean map, K, all detectors co-added) and ``hits`` are
    set once the mission is complete, and so is ``pol`` (the I, Q, U maps over all
    detectors, :class:`~gsc_harmonic.pipeline.polarization.PolMaps`) for a polarized
    one.  ``samples`` counts time-line samples (per detector x detectors) represented;
    ``computed_samples`` the pointings actually interpolated (fewer with ring-set reuse).
    """

    path: Path
    layout: str
    chunks_done: int
    n_chunks: int
    complete: bool
    samples: int
    computed_samples: int
    state: MissionState
    regions: list[str]
    detectors: list[str]
    nside: int
    maps: dict[str, NDArray[np.float64]] = field(default_factory=dict)
    hits: NDArray[np.int64] | None = None
    timings: dict[str, float] = field(default_factory=dict)
    pol: PolMaps | None = None


def stream_mission(scan: PlanckScan, engine: HarmonicEngine, path: str | os.PathLike, *,
                   options: MissionConfig = MissionConfig(), nside: int = 32, resume: bool = False,
                   progress: bool = True, nthreads: int = 0, attrs: Mapping[str, Any] | None = None,
                   identity: str | None = None, prefetch: bool = False,
                   on_chunk: Callable[[int, int], None] | None = None, comm: Any = None,
                   polarized: bool | None = None) -> MissionResult | None:
    """Stream a mission into the HDF5 file ``path`` (written in place; layout in docs/file_formats.md).

    Parameters
    ----------
    scan : PlanckScan
    engine : HarmonicEngine
        Built once; its interpolators serve every chunk.
    path : path-like
        HDF5 file.  ``resume=False`` creates it (replacing any file there);
        ``resume=True`` continues it from its ``chunks_done`` (or creates it if absent).
    options : MissionConfig
        Chunking, ring-set reuse, what is written and how.
    nside : int
        HEALPix nside of the co-added maps and pixels.
    nthreads : int
        Threads for pointing generation, pixelisation, binning and compression (0 = all cores).
    attrs : mapping, optional
        Extra root attributes (e.g. ``config``).
    identity : str, optional
        Text that must equal the file's ``identity`` attribute to resume (default: built
        from the scan, the engine settings, the options and the nside).
    prefetch : bool
        Generate the next chunk's pointing on a background thread during this chunk's
        interpolation (the same results); pays off only when the interpolators leave
        cores idle (docs/mission.md, Performance).
    on_chunk : callable, optional
        ``on_chunk(chunks_done, n_chunks)`` after each committed chunk (an exception
        raised there interrupts the run and leaves a resumable file).  SIGINT and SIGTERM
        (in the main thread) stop the run at the next chunk boundary instead of where they
        land, with :class:`~.interrupts.MissionInterrupted` (a ``KeyboardInterrupt``).
    comm : mpi4py communicator, optional
        Every rank calls this with the same arguments (and its own ``engine``); rank 0
        alone writes ``path`` (:mod:`.mpi`) and decides when the run ends: once complete,
        at a signal (the others then raise the same ``MissionInterrupted``) or at an error
        of its own (a ``ValueError`` on the others).  ``resume`` then continues from the
        last committed chunk.
    polarized : bool, optional
        Accumulate and write the I, Q, U maps (docs/file_formats.md).  Default: when the
        engine's sky is polarized or the detectors' psi_pol differ
        (:func:`~gsc_harmonic.pipeline.polarization.is_polarized`).

    Returns
    -------
    MissionResult on rank 0 (or without ``comm``); None on the other ranks.
    """
    t_start = time.perf_counter()
    path = Path(path)
    nthreads = int(nthreads) if nthreads else (os.cpu_count() or 1)
    if polarized is None:
        polarized = is_polarized(bool(getattr(engine.sky, "polarized", False)), [d.psi_pol for d in scan.detectors])
    plan = ChunkPlan.from_scan(scan, options, nside, polarized=polarized, lmax=max(s.lmax for s in engine.settings))
    identity = identity if identity is not None else default_identity(scan, engine, options, nside)
    rank, size = rank_and_size(comm)
    # threads for the maps' reductions and the TOD compression (numpy, zlib release the GIL)
    workers = ThreadPoolExecutor(max_workers=nthreads) if nthreads > 1 else None
    computer = ChunkComputer(ChunkPointing(scan, plan, nthreads), engine, plan, options, workers, prefetch)
    if rank != 0:
        _worker(comm, rank, size, computer, plan.n_chunks, workers)
        return None
    timings = {k: 0.0 for k in TIMING_KEYS}
    with deferred_interrupts() as interrupts:  # from here on a signal stops the run at a chunk boundary only
        try:
            f = open_mission_file(path, resume, identity, plan, scan, engine, options, attrs)
        except Exception as exc:
            if workers is not None:
                workers.shutdown(wait=True)
            announce_start(comm, 0, str(exc))
            raise
        with f:
            state = read_state(f)
            announce_start(comm, state.chunks_done)
            bar = None
            if progress and state.chunks_done < plan.n_chunks:
                bar = tqdm(total=plan.n_det * plan.n_samples, initial=plan.samples_before(state.chunks_done),
                           unit="sample", unit_scale=True, desc=f"mission ({plan.layout})", leave=False)
            own = computer.run(chunks_of_rank(0, size, state.chunks_done, plan.n_chunks))
            try:
                state, computed = _commit_chunks(f, plan, state, own, comm, computer.regions, options, workers,
                                                 timings, bar, on_chunk, path, interrupts)
            except BaseException as exc:  # a signal at a boundary, on_chunk's exception, an error: all ranks stop
                _end_workers(comm, size, plan.n_chunks, exc)
                raise
            finally:
                own.close()
                _shutdown(workers)
                if bar is not None:
                    bar.close()
            _end_workers(comm, size, plan.n_chunks, None)
            result = MissionResult(path=path, layout=plan.layout, chunks_done=state.chunks_done,
                                   n_chunks=plan.n_chunks, complete=state.chunks_done == plan.n_chunks,
                                   samples=plan.n_det * plan.n_samples, computed_samples=computed, state=state,
                                   regions=computer.regions, detectors=[d.name for d in plan.detectors],
                                   nside=plan.nside, timings=timings)
            if result.complete:
                complete_file(f, state, result.detectors, result.regions, plan.nside)
                mp, result.hits = state.maps(None)
                result.maps = {r: mp[j] for j, r in enumerate(result.regions)}
                result.pol = state.pol_maps(result.regions)
    timings["total_s"] = time.perf_counter() - t_start
    log.info("mission %s: %d/%d chunks, %s layout, %.1f s", path, result.chunks_done, plan.n_chunks, plan.layout,
             timings["total_s"])
    return result


def _shutdown(workers: Executor | None) -> None:
    if workers is not None:
        workers.shutdown(wait=True, cancel_futures=True)


def _worker(comm: Any, rank: int, size: int, computer: ChunkComputer, n_chunks: int,
            workers: Executor | None) -> None:
    """Rank r > 0: compute and send this rank's chunks until rank 0 ends the run (its signals are rank 0's)."""
    with deferred_interrupts() as interrupts:
        try:
            done = wait_for_start(comm)
            signum, error = _serve_chunks(comm, computer.run(chunks_of_rank(rank, size, done, n_chunks)), n_chunks)
        finally:
            _shutdown(workers)
        own = interrupts.clear()  # rank 0 decides when the run stops
        if error is not None:
            raise ValueError(f"rank 0 stopped the mission: {error}")
        if signum:
            raise MissionInterrupted(signum)
        if own is not None:
            log.warning("rank %d: %s ignored: only a signal to rank 0 stops an MPI mission", rank,
                        signal.Signals(own).name)


def _serve_chunks(comm: Any, chunks: Generator[tuple[int, Chunk], None, None],
                  end_tag: int) -> tuple[int, str | None]:
    """Rank r > 0: send each chunk (tag c) until rank 0's end message (tag ``end_tag``): ``(signum, error)``.

    The end message is looked for after each send, so a stopped run costs a worker at most
    the chunk it is computing; the reply ``None`` tells rank 0 that nothing more follows.
    """
    try:
        for c, chunk in chunks:
            comm.send(chunk, dest=0, tag=c)
            if comm.Iprobe(source=0, tag=end_tag):
                break
    finally:
        chunks.close()
    signum, error = comm.recv(source=0, tag=end_tag)
    comm.send(None, dest=0, tag=end_tag)
    return int(signum), error


def _end_workers(comm: Any, size: int, end_tag: int, exc: BaseException | None) -> None:
    """Rank 0: end the run on every other rank, complete (``exc`` None) or stopped by ``exc``.

    Sends ``(signum, error)``: ``(0, None)``, an interrupt's signal (SIGINT unless it
    carries one), or the text of any other exception.  Chunks a worker sent after the
    last committed one are received and dropped (a resume recomputes them) until its
    ``None``, so that no rank is left blocked in a send (nor rank 0 in ``MPI_Finalize``).
    """
    if comm is None:
        return
    if exc is None:
        message: tuple[int, str | None] = (0, None)
    elif isinstance(exc, KeyboardInterrupt):
        message = (int(getattr(exc, "signum", signal.SIGINT)), None)
    else:
        message = (0, f"{type(exc).__name__}: {exc}")
    requests = [comm.isend(message, dest=w, tag=end_tag) for w in range(1, size)]
    for w in range(1, size):
        while comm.recv(source=w) is not None:  # any tag: the chunks still on their way, then None
            pass
    for req in requests:
        req.wait()


def _commit_chunks(f: h5py.File, plan: ChunkPlan, state: MissionState, own: Iterator[tuple[int, Chunk]], comm: Any,
                   regions: list[str], options: MissionConfig, workers: Executor | None, timings: dict[str, float],
                   bar: Any, on_chunk: Callable[[int, int], None] | None, path: Path,
                   interrupts: DeferredInterrupts) -> tuple[MissionState, int]:
    """Write and commit the chunks after ``state``, in order: this rank's from ``own``, the others' received.

    ``interrupts.check()`` runs at each chunk boundary (before a chunk and after the last):
    a recorded signal stops the run there, never inside a write or a commit.
    """
    size = rank_and_size(comm)[1]
    computed = 0
    try:
        for c in range(state.chunks_done, plan.n_chunks):
            interrupts.check()  # the boundary: chunks 0 ... c - 1 committed, chunk c not started
            if owner(c, size) == 0:
                c_own, chunk = next(own)
                assert c_own == c
            else:  # commits stay in chunk order, so the file is the serial one
                t0 = time.perf_counter()
                chunk = receive_chunk(comm, c, size)
                timings["wait_s"] += time.perf_counter() - t0
            t3 = time.perf_counter()
            write_chunk(f, plan, c, chunk, regions, options, workers)
            t4 = time.perf_counter()
            state = commit_chunk(f, state, chunk, c)
            t5 = time.perf_counter()
            for k, v in zip(TIMING_KEYS, (*chunk.times, t4 - t3, t5 - t4)):
                timings[k] += v
            computed += chunk.computed
            log.debug("chunk %d/%d committed", c + 1, plan.n_chunks)
            if bar is not None:
                bar.update(plan.samples_before(c + 1) - plan.samples_before(c))
            if on_chunk is not None:
                on_chunk(c + 1, plan.n_chunks)
        interrupts.check()  # the boundary after the last chunk (the maps are not written yet)
    except BaseException as exc:
        log.warning("mission interrupted after %d of %d chunks (%s); %s holds them: continue with resume=True",
                    state.chunks_done, plan.n_chunks, type(exc).__name__, path)
        raise
    return state, computed
