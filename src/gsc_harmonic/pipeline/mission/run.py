"""``run_mission``: a planck-preset mission from a configuration, into an output directory."""
from __future__ import annotations

import json
import logging
import math
import os
import time
from pathlib import Path
from typing import Any, Callable, Mapping

import ducc0
import h5py

from ...beams.regions import region_integral
from ...config import RunConfig, config_to_toml
from ...convolve.harmonic import HarmonicEngine
from ...io.atomic import os_error_naming, write_json, write_text
from ...io.maps_fits import write_iqu_maps_fits, write_maps_fits
from ...io.run_dir import check_resumable_dir
from ...io.run_manifest import begin_run, finish_run, read_manifest, run_identity
from ...maps.pol_binning import POL_RCOND_THRESHOLD
from ...scan.from_config import scan_from_config
from ..paper_run import build_regions, build_sky, harmonic_settings
from ..summary import run_summary
from .chunking import mission_npoints
from .layout import MISSION_FILE, PARTIAL_FILE, check_resumable, read_maps, read_state
from .stream import MissionResult, stream_mission

log = logging.getLogger(__name__)

__all__ = ["run_mission", "mission_summary", "mission_identity", "config_identity"]


def mission_identity(cfg: RunConfig) -> dict[str, Any]:
    """What must match to resume a configured mission (``run.json``'s and ``mission.h5``'s ``identity``).

    :func:`~gsc_harmonic.io.run_manifest.run_identity` (the configuration, ``output.nside``
    included, and the sha256 of every input file) and ``threads``, the thread count of the
    interpolation: ``engine.nthreads``, or ducc0's default when it is 0.  ducc0's results
    differ in the last bits (~1e-16 relative) between thread counts, so a mission continued
    with another count would not equal an uninterrupted one (docs/mission.md).
    """
    threads = int(cfg.engine.nthreads) or int(ducc0.misc.thread_pool_size())
    return run_identity(cfg, threads=threads)


def config_identity(cfg: RunConfig) -> str:
    """:func:`mission_identity` as JSON text (the ``identity`` attribute of ``mission.h5``)."""
    return json.dumps(mission_identity(cfg), sort_keys=True)


def run_mission(cfg: RunConfig, out_dir: str | os.PathLike, *, resume: bool = False, progress: bool = True,
                on_chunk: Callable[[int, int], None] | None = None,
                pattern_dir: str | os.PathLike | None = None, comm: Any = None) -> MissionResult | None:
    """Simulate a planck-preset mission into ``out_dir`` (the ``gsc-harmonic run`` products of a mission).

    Writes ``out_dir/mission.partial.h5`` chunk by chunk, renamed ``mission.h5`` once complete,
    then ``maps.fits`` (co-added over detectors: one column per region + hits; a polarized
    mission's I, Q, U per region + hits), ``config.toml`` and ``summary.json``
    (docs/file_formats.md).

    Parameters
    ----------
    cfg : RunConfig
        ``scan.preset = "planck"``, ``engine.kind = "harmonic"``; ``[mission]`` sets the streaming.
    out_dir : path-like
        Created if missing (the caller decides whether a non-empty one may be used:
        :func:`gsc_harmonic.io.run_dir.prepare_run_dir`).  Its manifest ``run.json`` is
        written first (``"status": "incomplete"``) and last (``"complete"``, the product
        files listed; docs/file_formats.md, "Run directory").
    resume : bool
        Continue ``mission.partial.h5`` from its last committed chunk; start afresh when
        there is none; only rewrite the products when ``mission.h5`` is complete.  The
        directory's manifest (when it has one) and the file must have been written with the
        same :func:`mission_identity` (a ValueError names the keys that differ, old -> new).
        ``False``: start from scratch (replacing any partial file).
    progress : bool
        tqdm progress bar.
    on_chunk : callable, optional
        ``on_chunk(chunks_done, n_chunks)`` after each committed chunk.
    pattern_dir : path-like, optional
        Where the reference pattern's GRASP files are written (default: a temporary directory).
    comm : mpi4py communicator, optional
        Run on every rank of ``comm``: each builds its own engine and computes its share of
        the chunks (:func:`stream_mission`); rank 0 writes every file and returns the
        result, the other ranks return None.
    """
    if cfg.scan.preset != "planck":
        raise ValueError(f"run_mission needs scan.preset = 'planck', got {cfg.scan.preset!r}")
    if cfg.engine.kind != "harmonic":
        raise ValueError(f"run_mission needs engine.kind = 'harmonic', got {cfg.engine.kind!r} "
                         "(the direct engine cannot stream a mission)")
    rank = 0 if comm is None else int(comm.Get_rank())
    out = Path(out_dir)
    final, partial = out / MISSION_FILE, out / PARTIAL_FILE
    ident = mission_identity(cfg)
    identity = json.dumps(ident, sort_keys=True)
    manifest = _start(out, ident, identity, resume, comm)
    timings: dict[str, float] = {}
    scan = scan_from_config(cfg.scan)
    t0 = time.perf_counter()
    regions = build_regions(cfg.beam, pattern_dir)
    integrals = {r.name: region_integral(r) for r in regions}
    norm = float(sum(integrals.values()))
    sky = build_sky(cfg.sky)
    timings["pattern_sky_s"] = time.perf_counter() - t0

    finished = resume and final.exists()
    if comm is not None:
        finished = comm.bcast(finished, root=0)
    if finished and rank != 0:
        return None
    if finished:
        result = _result_from_file(final, identity)
    else:
        if not resume and final.exists() and rank == 0:
            final.unlink()
        t0 = time.perf_counter()
        settings = harmonic_settings(cfg)
        engine = HarmonicEngine(sky, regions, settings, norm=norm,
                                npoints=mission_npoints(scan, cfg.mission.ring_set_reuse,
                                                        lmax=max(s.lmax for s in settings)))
        timings["engine_setup_s"] = time.perf_counter() - t0
        timings.update({f"harmonic/{k}": v for k, v in engine.timings.items()})
        try:
            result = stream_mission(scan, engine, partial, options=cfg.mission, nside=cfg.output.nside,
                                    resume=resume, progress=progress, nthreads=cfg.engine.nthreads,
                                    attrs={"config": config_to_toml(cfg)}, identity=identity, on_chunk=on_chunk,
                                    comm=comm)
            if result is None:  # an MPI worker: rank 0 writes the products
                return None
            os.replace(partial, final)
        except OSError as exc:  # e.g. disk full inside h5py, whose message names no file
            raise os_error_naming(exc, partial) from exc
        timings.update(result.timings)
        timings.update({f"harmonic/{k}": v for k, v in engine.timings.items()})
        result.path = final
    result.timings = timings
    files = _write_products(out, cfg, result, {k: v / norm for k, v in integrals.items()}, comm)
    finish_run(out, manifest, [final, *files])
    return result


def _start(out: Path, identity: dict[str, Any], identity_text: str, resume: bool, comm: Any) -> dict[str, Any] | None:
    """Rank 0: check that a resumed directory and file hold this mission, then mark ``out`` incomplete.

    Returns the manifest written (None on the other ranks); under MPI every rank raises
    rank 0's error, if any.
    """
    manifest, error = None, None
    if comm is None or comm.Get_rank() == 0:
        try:
            out.mkdir(parents=True, exist_ok=True)
            if resume:
                if read_manifest(out) is not None:
                    check_resumable_dir(out, identity)
                final, partial = out / MISSION_FILE, out / PARTIAL_FILE
                started = final if final.exists() else partial
                if started.exists():
                    with h5py.File(started, "r") as f:
                        check_resumable(f, started, identity_text)
            manifest = begin_run(out, "mission", identity, resume=resume)
        except Exception as exc:
            if comm is None:
                raise
            error = exc
    if comm is not None:
        message = comm.bcast(None if error is None else str(error), root=0)
        if error is not None:
            raise error
        if message is not None:
            raise ValueError(message)
    return manifest


def _write_products(out: Path, cfg: RunConfig, result: MissionResult, fractions: Mapping[str, float],
                    comm: Any) -> list[Path]:
    """``maps.fits``, ``config.toml`` and ``summary.json`` of a complete mission (rank 0); the paths written."""
    if result.pol is None:
        maps = write_maps_fits(out / "maps.fits", result.maps, result.hits, nside=cfg.output.nside, coord="G")
    else:
        maps = write_iqu_maps_fits(out / "maps.fits", result.pol.maps, result.hits, nside=cfg.output.nside,
                                   rcond_threshold=result.pol.rcond_threshold, coord="G")
    conf = write_text(out / "config.toml", config_to_toml(cfg))
    summary = mission_summary(result, fractions)
    summary["mpi_ranks"] = 1 if comm is None else int(comm.Get_size())
    return [Path(maps), conf, write_json(out / "summary.json", summary)]


def _result_from_file(path: Path, identity: str) -> MissionResult:
    """The result of a complete ``mission.h5`` written with ``identity`` (nothing recomputed)."""
    with h5py.File(path, "r") as f:
        check_resumable(f, path, identity)
    maps, hits = read_maps(path)
    log.info("%s is complete; rewriting the products only", path)
    with h5py.File(path, "r") as f:
        a = f.attrs
        state = read_state(f)
        dets, regs = [str(d) for d in a["detectors"]], [str(r) for r in a["regions"]]
        pol = state.pol_maps(regs, float(a.get("pol_rcond_threshold", POL_RCOND_THRESHOLD)))
        return MissionResult(path=path, layout=str(a["layout"]), chunks_done=state.chunks_done,
                             n_chunks=int(a["n_chunks"]), complete=bool(a["complete"]),
                             samples=len(dets) * int(a["n_samples"]), computed_samples=0, state=state,
                             regions=regs, detectors=dets, nside=int(a["nside"]), maps=maps, hits=hits, pol=pol)


def mission_summary(result: MissionResult, fractions: Mapping[str, float] | None = None) -> dict:
    """Per-region statistics of the time lines and co-added maps (K), layout, chunks, timings (``summary.json``).

    A polarized mission adds its I, Q, U maps' statistics (:func:`~gsc_harmonic.pipeline.summary.pol_summary`).
    """
    n = result.samples  # time-line samples of all detectors
    streams = {}
    for j, r in enumerate(result.regions):
        st = result.state.stats[:, j]
        streams[r] = (float(st[:, 0].min()), float(st[:, 1].max()),
                      float(math.sqrt(max(st[:, 3].sum(), 0.0) / n)) if n else None)
    head = {"engine": "harmonic", "scan": "planck", "layout": result.layout, "nside": result.nside,
            "detectors": result.detectors, "n_samples": result.samples, "chunks": result.n_chunks}
    return run_summary(head, streams, result.maps, result.hits, result.nside, fractions,
                       tail={"timings_s": result.timings}, pol=result.pol)
