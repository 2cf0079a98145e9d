"""The ``mission.h5`` file: its names, its creation, resuming it, and its readers.

The layout (datasets, shapes, units, attributes) is specified in
``docs/file_formats.md``; this module is the only one that spells a dataset
name.  The root attribute ``format`` identifies the file (``FORMAT``).
"""
from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path
from typing import Any, Mapping

import ducc0
import h5py
import numpy as np
from numpy.typing import NDArray

from ..._version import __version__
from ...config import MissionConfig
from ...convolve.harmonic import HarmonicEngine
from ...io.run_manifest import describe_differences, identity_differences
from ...maps.binning import UNSEEN
from ...maps.pol_binning import POL_RCOND_THRESHOLD
from ...scan.planck import PlanckScan
from .binning import MissionState
from .chunking import ChunkPlan

__all__ = ["FORMAT", "MISSION_FILE", "PARTIAL_FILE", "POINTING_COLUMNS", "signal_name", "pointing_name",
           "detector_maps_name", "COADD_MAPS", "IQU_MAPS", "STATE_SUM", "STATE_HITS", "STATE_STATS", "STATE_POL_ATA",
           "STATE_POL_ATD", "compression", "default_identity", "create_mission_file", "open_mission_file",
           "check_resumable", "read_state", "write_state", "write_maps", "expand_ring_set", "read_signal",
           "read_maps", "read_iqu_maps"]

#: the root attribute ``format``: identifies the file and its layout version (not a module path)
FORMAT = "gsc_harmonic.mission/1"
MISSION_FILE = "mission.h5"
PARTIAL_FILE = "mission.partial.h5"
POINTING_COLUMNS = ("theta", "phi", "psi", "pixel")
COADD_MAPS = "maps/coadd"
#: a polarized mission's I, Q, U maps over all detectors: ``<region>`` (3, npix) and ``rcond`` (npix,)
IQU_MAPS = "maps/coadd_iqu"
STATE_SUM, STATE_HITS, STATE_STATS = "state/sum", "state/hits", "state/stats"
#: a polarized mission's running I, Q, U normal equations (only in its files; absent from intensity-only ones)
STATE_POL_ATA, STATE_POL_ATD = "state/pol_ata", "state/pol_atd"


def signal_name(detector: str, region: str) -> str:
    return f"signal/{detector}/{region}"


def pointing_name(detector: str, column: str) -> str:
    return f"pointing/{detector}/{column}"


def detector_maps_name(detector: str) -> str:
    return f"maps/detector/{detector}"


def compression(kind: str, layout: str) -> dict[str, Any]:
    """h5py filter arguments; ``"auto"`` = gzip for a time line, none for a ring set."""
    if kind == "auto":
        kind = "gzip" if layout == "timeline" else "none"
    if kind == "gzip":
        return dict(compression="gzip", compression_opts=1, shuffle=True)
    if kind == "lzf":
        return dict(compression="lzf", shuffle=True)
    if kind == "none":
        return {}
    raise ValueError(f"compression must be 'auto', 'gzip', 'lzf' or 'none', got {kind!r}")


def default_identity(scan: PlanckScan, engine: HarmonicEngine, options: MissionConfig, nside: int) -> str:
    """What must match to resume a file (its ``identity`` attribute, a JSON object) without a configuration.

    The scan, the engine's settings (with the thread count the interpolation resolves to:
    ducc0's last bits depend on it), the regions' names and integrals, the
    normalisation, the options, the nside, and the sky's name and the sha256 of the
    a_lm each region's interpolator takes (two skies of one name differ there).
    :func:`~.run.run_mission` passes :func:`~.run.mission_identity` instead.
    """
    settings = [dict(lmax=s.lmax, kmax=s.kmax, epsilon=s.epsilon, precision=s.precision,
                     threads=int(s.nthreads) or int(ducc0.misc.thread_pool_size())) for s in engine.settings]
    sky = hashlib.sha256()
    for r, s in zip(engine.regions, engine.settings):
        alm = engine.sky.alm_teb(s.lmax) if engine.ncomp[r.name] == 3 else engine.sky.alm(s.lmax)
        sky.update(np.ascontiguousarray(alm).tobytes())
    return json.dumps(dict(scan=repr(scan), settings=settings, regions=[r.name for r in engine.regions],
                           integrals={k: repr(v) for k, v in engine.integrals.items()}, norm=repr(engine.norm),
                           options=repr(options), nside=int(nside), sky=engine.sky.name,
                           sky_sha256=sky.hexdigest()), sort_keys=True)


def _root_attrs(plan: ChunkPlan, scan: PlanckScan, engine: HarmonicEngine, options: MissionConfig,
                identity: str, attrs: Mapping[str, Any] | None) -> dict[str, Any]:
    root = {"format": FORMAT, "units": "K", "coord": "G", "nside": plan.nside, "engine": "harmonic",
            "package_version": __version__, "config": "", "identity": identity, "layout": plan.layout,
            "sample_rate_hz": float(scan.sample_rate), "spin_period_s": float(scan.spin_period),
            "pointing_period_s": float(scan.pointing_period), "n_periods": int(plan.n_periods),
            "n_samples": int(plan.n_samples), "samples_per_spin": int(scan.samples_per_spin or -1),
            "spins_per_period": int(scan.spins_per_period or -1), "chunk_periods": plan.chunk_periods,
            "n_chunks": plan.n_chunks, "detectors": [d.name for d in plan.detectors],
            "regions": [r.name for r in engine.regions], "pattern_integral": float(engine.norm),
            "tod_precision": options.tod_precision, "write_tod": bool(options.write_tod),
            "write_pointing": bool(options.write_pointing)}
    if plan.circles is not None:  # a time line from resampled circles (docs/file_formats.md)
        root["circle_resampling"] = plan.circles.attr()
    if plan.polarized:  # an intensity-only file keeps the attributes it always had
        root.update(polarized=True, pol_rcond_threshold=POL_RCOND_THRESHOLD, pol_convention="COSMO")
    root.update(attrs or {})
    return root


def _hdf5_chunks(plan: ChunkPlan, scan: PlanckScan) -> tuple[int, ...]:
    # HDF5 chunks never straddle two mission chunks when periods hold whole samples (each write
    # then fills whole HDF5 chunks: no read-modify-write of compressed data)
    npp = scan.samples_per_period
    if plan.rings:
        return (min(plan.chunk_periods, plan.n_periods), plan.samples_per_spin)
    if npp is not None:
        return (min(npp, 1 << 20, plan.n_samples),)
    return (min(1 << 17, plan.n_samples),)


def create_mission_file(f: h5py.File, plan: ChunkPlan, scan: PlanckScan, engine: HarmonicEngine,
                        options: MissionConfig, identity: str, attrs: Mapping[str, Any] | None = None) -> None:
    """Write a new mission's attributes, periods, empty TOD datasets and empty state into the open file ``f``."""
    for k, v in _root_attrs(plan, scan, engine, options, identity, attrs).items():
        f.attrs[k] = v
    n_periods, regs = plan.n_periods, [r.name for r in engine.regions]
    pg = f.create_group("periods")
    pg.create_dataset("first_sample", data=scan.period_first_sample(np.arange(n_periods + 1)))
    pg.create_dataset("start_time_s", data=scan.period_start_time(np.arange(n_periods)))
    pg.create_dataset("spin_axis_ecl", data=scan.period_spin_axes(np.arange(n_periods)))
    comp = compression(options.compression, plan.layout)
    chunks, shape = _hdf5_chunks(plan, scan), plan.tod_shape
    for d in plan.detectors:
        if options.write_tod:
            g = f.create_group(f"signal/{d.name}")
            g.attrs.update(theta_b=d.theta_b, phi_b=d.phi_b, psi_pol=d.psi_pol, units="K")
            for r in regs:
                g.create_dataset(r, shape=shape, dtype=plan.tod_dtype, chunks=chunks, fillvalue=np.nan, **comp)
        if options.write_pointing:
            g = f.create_group(f"pointing/{d.name}")
            g.attrs.update(units="rad", coord="G")
            for a in POINTING_COLUMNS[:3]:
                g.create_dataset(a, shape=shape, dtype=np.float64, chunks=chunks, fillvalue=np.nan, **comp)
            g.create_dataset("pixel", shape=shape, dtype=np.int64, chunks=chunks, fillvalue=-1, **comp)
            g["pixel"].attrs.update(ordering="RING", nside=plan.nside)
    st = MissionState.empty(plan.n_det, len(regs), plan.npix, polarized=plan.polarized)
    s = f.create_group("state")
    s.attrs["valid_slot"] = "chunks_done % 2"
    s.create_dataset("sum", data=np.stack([st.sums] * 2))
    s.create_dataset("hits", data=np.stack([st.hits] * 2))
    s.create_dataset("stats", data=np.stack([st.stats] * 2))
    if plan.polarized:
        s.create_dataset("pol_ata", data=np.stack([st.pol_ata] * 2))
        s.create_dataset("pol_atd", data=np.stack([st.pol_atd] * 2))
    f.attrs["chunks_done"] = 0
    f.attrs["complete"] = False
    f.flush()


def open_mission_file(path: Path, resume: bool, identity: str, plan: ChunkPlan, scan: PlanckScan,
                      engine: HarmonicEngine, options: MissionConfig, attrs: Mapping[str, Any] | None = None
                      ) -> h5py.File:
    """``path`` open for writing: continued (``resume`` and it exists; it must match ``identity``) or created."""
    resuming = resume and path.exists()
    f = h5py.File(path, "r+" if resuming else "w", track_order=True, rdcc_nbytes=64 << 20, rdcc_nslots=100_003)
    try:
        if resuming:
            check_resumable(f, path, identity, plan.polarized)
        else:
            create_mission_file(f, plan, scan, engine, options, identity, attrs)
    except BaseException:
        f.close()
        raise
    return f


def check_resumable(f: h5py.File, path: Path, identity: str, polarized: bool | None = None) -> None:
    """Raise ValueError unless ``f`` is a mission file written with this ``identity`` (and polarization).

    ``polarized`` (when given) must match whether the file holds the I, Q, U state
    (``state/pol_ata``): a file of a version without it cannot continue a polarized run.
    """
    if f.attrs.get("format") != FORMAT:
        raise ValueError(f"{path} is not a {FORMAT} file (format = {f.attrs.get('format')!r}); cannot resume it")
    stored = f.attrs.get("identity")
    if isinstance(stored, bytes):
        stored = stored.decode("utf-8")
    old, new = _json_or_text(stored), _json_or_text(identity)
    if old != new:
        diff = describe_differences(identity_differences(old, new))
        raise ValueError(f"{path} was written by a different configuration; cannot resume it"
                         + (f" (differs in {diff})" if diff else ""))
    if polarized is not None and polarized != (STATE_POL_ATA in f):
        raise ValueError(f"{path} holds {'no' if polarized else 'an'} I, Q, U state ({STATE_POL_ATA}) but this "
                         f"mission is {'' if polarized else 'not '}polarized (written by another version?); cannot "
                         "resume it: start again")


def _json_or_text(text: Any) -> Any:
    """An identity attribute: the JSON object it holds, or the text itself (an older or hand-made file)."""
    try:
        return json.loads(text)
    except (TypeError, ValueError):
        return text


def read_state(f: h5py.File) -> MissionState:
    """The running state of the committed chunks (slot ``chunks_done % 2``)."""
    done = int(f.attrs["chunks_done"])
    slot = done % 2
    pol = (f[STATE_POL_ATA][slot], f[STATE_POL_ATD][slot]) if STATE_POL_ATA in f else (None, None)
    return MissionState(f[STATE_SUM][slot], f[STATE_HITS][slot], f[STATE_STATS][slot], done, *pol)


def write_state(f: h5py.File, state: MissionState) -> None:
    """Write ``state`` into slot ``state.chunks_done % 2`` (the other slot keeps the committed one)."""
    slot = state.chunks_done % 2
    f[STATE_SUM][slot] = state.sums
    f[STATE_HITS][slot] = state.hits
    f[STATE_STATS][slot] = state.stats
    if state.pol_ata is not None:
        f[STATE_POL_ATA][slot] = state.pol_ata
        f[STATE_POL_ATD][slot] = state.pol_atd


def write_maps(f: h5py.File, state: MissionState, detectors: list[str], regions: list[str], nside: int) -> None:
    """The mean maps and hits per detector and co-added (``maps/``), from the final state."""
    if "maps" in f:  # written by a run stopped before it set "complete"
        del f["maps"]
    for i, d in enumerate(detectors):
        mp, hits = state.maps(i)
        g = f.require_group(detector_maps_name(d))
        for j, r in enumerate(regions):
            g.create_dataset(r, data=mp[j])
        g.create_dataset("hits", data=hits)
    mp, hits = state.maps(None)
    g = f.require_group(COADD_MAPS)
    for j, r in enumerate(regions):
        g.create_dataset(r, data=mp[j])
    g.create_dataset("hits", data=hits)
    pol = state.pol_maps(regions, float(f.attrs.get("pol_rcond_threshold", POL_RCOND_THRESHOLD)))
    if pol is not None:
        g = f.require_group(IQU_MAPS)
        for r, m in pol.maps.items():
            g.create_dataset(r, data=m)
        g.create_dataset("rcond", data=pol.rcond)
        g.attrs.update(rcond_threshold=pol.rcond_threshold, pol_convention="COSMO", stokes="I, Q, U")
    f["maps"].attrs.update(units="K", coord="G", nside=int(nside), ordering="RING", unseen=UNSEEN)


# ----------------------------------------------------------------------------
# Reading
# ----------------------------------------------------------------------------
def expand_ring_set(rings: NDArray, spins_per_period: int) -> NDArray:
    """Time line (n_periods * spins_per_period * samples_per_spin,) of a ring set (n_periods, samples_per_spin)."""
    rings = np.asarray(rings)
    return np.tile(rings[:, None, :], (1, int(spins_per_period), 1)).reshape(-1)


def read_signal(path: str | os.PathLike, detector: str, region: str, k0: int = 0,
                k1: int | None = None) -> NDArray:
    """Time line of ``signal/<detector>/<region>`` (K) for samples k0 <= k < k1, ring sets expanded."""
    with h5py.File(path, "r") as f:
        ds = f[signal_name(detector, region)]
        n = int(f.attrs["n_samples"])
        k1 = n if k1 is None else int(k1)
        if not 0 <= k0 <= k1 <= n:
            raise ValueError(f"read_signal: need 0 <= k0 <= k1 <= {n}, got {k0}, {k1}")
        if f.attrs["layout"] == "timeline":
            return ds[k0:k1]
        nps, nspp = int(f.attrs["samples_per_spin"]), int(f.attrs["spins_per_period"])
        per = nps * nspp
        p0, p1 = k0 // per, -(-k1 // per)
        line = expand_ring_set(ds[p0:p1], nspp)
        return line[k0 - p0 * per:k1 - p0 * per]


def read_maps(path: str | os.PathLike, detector: str | None = None
              ) -> tuple[dict[str, NDArray[np.float64]], NDArray[np.int64]]:
    """Mean maps (region -> K, UNSEEN where unobserved) and hits of a complete mission file."""
    with h5py.File(path, "r") as f:
        if not bool(f.attrs.get("complete", False)):
            raise ValueError(f"{path}: the mission is not complete ({f.attrs.get('chunks_done')} of "
                             f"{f.attrs.get('n_chunks')} chunks); resume it first")
        g = f[COADD_MAPS] if detector is None else f[detector_maps_name(detector)]
        regs = [str(r) for r in f.attrs["regions"]]
        return {r: g[r][()] for r in regs}, g["hits"][()]


def read_iqu_maps(path: str | os.PathLike
                  ) -> tuple[dict[str, NDArray[np.float64]], NDArray[np.int64], NDArray[np.float64]]:
    """I, Q, U maps (region -> (3, npix), K, UNSEEN where unsolved), hits and rcond of a complete polarized mission."""
    with h5py.File(path, "r") as f:
        if not bool(f.attrs.get("complete", False)):
            raise ValueError(f"{path}: the mission is not complete ({f.attrs.get('chunks_done')} of "
                             f"{f.attrs.get('n_chunks')} chunks); resume it first")
        if IQU_MAPS not in f:
            raise ValueError(f"{path}: not a polarized mission (no {IQU_MAPS})")
        g = f[IQU_MAPS]
        regs = [str(r) for r in f.attrs["regions"]]
        return {r: g[r][()] for r in regs}, f[COADD_MAPS]["hits"][()], g["rcond"][()]
