"""Benchmark: the project's harmonic engine beside its peers, on identical inputs (docs/performance.md).

Numbers are measured here, printed and saved as JSON; nothing is asserted.  The peers are
optional extras (``pip install ".[peers]"``), never imported by the package or its tests; an
engine that cannot be imported is reported as such ("toast: not installed") and skipped.

    python validate/benchmark_peers.py --json validate-out/benchmark_peers.json
    python validate/benchmark_peers.py --samples 9800000 --json validate-out/benchmark_peers.json
    python validate/benchmark_peers.py --samples 200000 --ring-days 2 --repeat 1   # a quick check that it runs

Engines (each in a fresh process, so that its peak resident memory is its own):

* ``ours``: :class:`gsc_harmonic.convolve.harmonic.HarmonicEngine` with one region (the whole
  reference pattern), handed the same b_lk array as the peers (``beam_alm=``): no quadrature, the
  norm sqrt(4 pi) Re b_00 (docs/conventions.md #10).  The reference of every agreement.
* ``ours_from_pattern``: the same engine computing the b_lk from the pattern itself (its set-up
  includes the quadrature, reported apart): the engine as a run from a configuration uses it.
* ``ours_long_hint``: ``ours`` with the ``npoints`` hint of the ring-set mission's N samples instead of
  ``--samples`` (ducc0 then builds the larger cube that a time line of N samples pays off, as the
  peers' interpolators, which get no hint, do): what the time line of N samples costs us.
* ``ours_rings``: the mission path (:func:`gsc_harmonic.pipeline.mission.stream_mission`, maps only,
  ring-set reuse on) on the same scan, detector, region, b_lk (``beam_alm=``), sky and epsilon for
  ``--ring-days`` days (default a year), ``mission.chunk_periods`` = ``--ring-chunk-periods`` (256: a
  ring-set chunk of 24 periods is only 46800 samples per interpolation call, docs/mission.md): one circle
  per pointing period is interpolated and binned
  with its weight.  Its rate is the mission's samples per detector / (engine set-up + stream).
  For comparison every other engine is EXTRAPOLATED to the same number of samples N from its
  measured run: set-up + N / (its interpolation rate), which leaves out the pointing generation
  and memory of N samples that a peer would also need, so the peers' extrapolated rates are upper
  bounds.  Its agreement with ``ours``: the ring-set time line of a second, short mission with TOD
  (the periods covering ``--samples``), expanded by ``read_signal``, against ``ours`` sample by sample.
* ``ducc0``: bare ``ducc0.totalconvolve.Interpolator`` + ``interpol`` on the same a_lm and b_lk.
* ``toast``: TOAST 3 ``SimTotalconvolve`` on a one-detector satellite observation whose boresight
  quaternions are our beam frames, in a thin subclass that wraps phi into [0, 2 pi) (TOAST hands
  ducc0 phi in (-pi, pi], which ducc0 rejects), with ``pol=False``, ``dxx=False``, ``fwhm=0``.
  ``toast_fwhm4``: the same with TOAST's default ``fwhm`` = 4' (agreement only, ``--small``
  samples).
* ``litebird_sim``: ``litebird_sim.add_convolved_sky`` with ``single_precision=False``, the sky
  labelled with the pointings' frame (no rotation).  ``litebird_sim_e2g``: ecliptic pointings and a
  galactic sky, so that litebird_sim rotates the pointings itself (agreement only, ``--small``
  samples).

Inputs shared by all: the analytic reference pattern (:class:`gsc_harmonic.beams.reference.ReferencePattern`)
as one full-sphere region, b_lk by :func:`gsc_harmonic.beams.expand.region_beam_alm` at
(lmax, kmax); the synthetic 30 GHz Galaxy a_lm (:func:`gsc_harmonic.sky.galaxy.galaxy30`) at
lmax; the Planck-like scan's first ``--samples`` samples of its first detector
(:class:`gsc_harmonic.scan.planck.PlanckScan`); one epsilon.  Set-up and interpolation are timed
apart, each the fastest of ``--repeat``; memory is the peak resident set (VmHWM) of the
engine's process less its resident set once the inputs are loaded.  Agreement is
max |peer - ours| / max |ours| after the convention mapping of each peer (docs/performance.md):

* ducc0, litebird_sim: G = output / N, N = integral of the whole pattern (= sqrt(4 pi) Re b_00);
* TOAST: G(theta, phi, psi + pi) = output / N (TOAST adds pi to psi before ducc0).
"""
from __future__ import annotations

import argparse
import datetime
import importlib.metadata
import importlib.util
import multiprocessing as mp
import os
import platform
import queue
import resource
import sys
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np

from gsc_harmonic.io.atomic import write_json

PEERS = {"toast": "toast", "toast_fwhm4": "toast", "litebird_sim": "litebird_sim",
         "litebird_sim_e2g": "litebird_sim"}
ALL_ENGINES = ("ours", "ours_from_pattern", "ours_long_hint", "ours_rings", "ducc0", "toast", "toast_fwhm4", "litebird_sim",
               "litebird_sim_e2g")
#: the engines measured on all ``--samples`` that are extrapolated to the ring-set mission's N samples
EXTRAPOLATED = ("ours", "ours_from_pattern", "ours_long_hint", "ducc0", "toast", "litebird_sim")
#: the peers among them (the target: ours_rings >= the fastest of these)
FULL_PEERS = ("ducc0", "toast", "litebird_sim")
DAY_S = 86400.0


def rss_mib(field: str = "VmHWM") -> float:
    """Resident set of this process from /proc/self/status, MiB (``VmHWM``: peak; ``VmRSS``: now)."""
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(field + ":"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def machine_info() -> dict:
    """CPU model, cores, memory, Python and package versions of this machine."""
    cpu = platform.processor() or ""
    try:
        with open("/proc/cpuinfo") as fh:
            cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), cpu)
    except OSError:
        pass
    mem = 0.0
    try:
        with open("/proc/meminfo") as fh:
            mem = next(int(ln.split()[1]) for ln in fh if ln.startswith("MemTotal:")) / 2**20
    except (OSError, StopIteration):
        pass
    versions = {}
    for pkg in ("gsc_harmonic", "ducc0", "numpy", "healpy", "toast", "litebird_sim"):
        try:
            versions[pkg] = importlib.metadata.version(pkg)
        except importlib.metadata.PackageNotFoundError:
            versions[pkg] = "not installed"
    return {"host": platform.node(), "cpu": cpu, "cores": os.cpu_count(), "memory_gib": round(mem, 1),
                "python": platform.python_version(), "versions": versions}


def run_in_child(target, *args) -> dict:
    """``target(*args)`` in a fresh spawned process: the dict it returns, or the error it died of."""
    ctx = mp.get_context("spawn")
    q = ctx.Queue()
    p = ctx.Process(target=_guarded, args=(q, target) + args)
    p.start()
    out = None
    while out is None:
        try:
            out = q.get(timeout=5.0)
        except queue.Empty:  # is the child still alive?
            if not p.is_alive():
                out = {"status": f"failed: process died (exit code {p.exitcode}; out of memory?)"}
    p.join()
    return out


def _guarded(q, target, *args) -> None:
    try:
        q.put(target(*args))
    except Exception as exc:  # noqa: BLE001 - any failure of one engine is reported in its row, not fatal
        where = traceback.extract_tb(exc.__traceback__)[-1]
        q.put({"status": f"failed: {type(exc).__name__}: {exc} ({Path(where.filename).name}:{where.lineno})"})


def best(times: list[float]) -> float:
    """Fastest of the repeats, seconds."""
    return float(min(times))


# --------------------------------------------------------------------------- inputs

def prepare_inputs(work: Path, lmax: int, kmax: int, n: int, small: int, nthreads: int) -> dict:
    """Sky a_lm, b_lk, pointings (galactic; ecliptic for the first ``small``) and FITS copies in ``work``."""
    import healpy as hp

    from gsc_harmonic.beams.expand import region_beam_alm
    from gsc_harmonic.beams.reference import ReferencePattern
    from gsc_harmonic.beams.regions import split_regions
    from gsc_harmonic.conventions import frames_to_euler
    from gsc_harmonic.scan.planck import PlanckScan
    from gsc_harmonic.sky.galaxy import galaxy30

    region = split_regions(ReferencePattern(), (), names=["full"])[0]
    sky = galaxy30(nside=128, lmax=lmax).alm(lmax)
    blm, integral = region_beam_alm(region, lmax, kmax, nthreads=nthreads)
    scan = PlanckScan()
    det = scan.detectors[0]
    ptg = scan.pointing(0, n, det, nthreads=nthreads)
    ptg_e = frames_to_euler(scan.beam_frames(np.arange(min(small, n)), det, coord="E"))
    for name, arr in (("sky", sky), ("blm", blm), ("ptg", ptg), ("ptg_e", ptg_e)):
        np.save(work / f"{name}.npy", arr)
    hp.write_alm(str(work / "sky.fits"), sky, lmax=lmax, overwrite=True)
    hp.write_alm(str(work / "beam.fits"), blm, lmax=lmax, mmax_in=kmax, overwrite=True)
    return {"norm": float(integral), "pattern": region.pattern.name, "detector": det.name,
                "n_samples": int(n), "small": int(min(small, n))}


def _load(work: Path, small: bool = False) -> tuple:
    ptg = np.load(work / "ptg.npy")
    if small:
        ptg = np.ascontiguousarray(ptg[: np.load(work / "ptg_e.npy", mmap_mode="r").shape[0]])
    return np.load(work / "sky.npy"), np.load(work / "blm.npy"), ptg


# --------------------------------------------------------------------------- engines (child processes)

def engine_ours(work: Path, lmax: int, kmax: int, eps: float, nthreads: int, repeat: int,
                from_pattern: bool = False, hint: int | None = None) -> dict:
    """HarmonicEngine, the whole pattern as one region, handed the peers' b_lk (or, ``from_pattern``,
    computing them); the given-b_lk run also saves G at psi + pi (untimed, for TOAST).  ``hint``: the
    ``npoints`` hint (default the samples interpolated here; ``ours_long_hint``: the ring-set mission's N)."""
    from gsc_harmonic.beams.reference import ReferencePattern
    from gsc_harmonic.beams.regions import split_regions
    from gsc_harmonic.convolve.harmonic import HarmonicEngine, HarmonicSettings
    from gsc_harmonic.sky.base import Sky

    sky_alm, blm, ptg = _load(work)
    sky = Sky(alm=sky_alm, name="galaxy30")
    region = split_regions(ReferencePattern(), (), names=["full"])
    st = HarmonicSettings(lmax=lmax, kmax=kmax, epsilon=eps, precision="float64", nthreads=nthreads)
    given = None if from_pattern else {"full": blm}
    base = rss_mib("VmRSS")
    setup, interp, blk = [], [], []
    for _ in range(repeat):
        eng = None
        t0 = time.perf_counter()
        eng = HarmonicEngine(sky, region, st, npoints=hint or ptg.shape[0], beam_alm=given)
        setup.append(time.perf_counter() - t0)
        blk.append(eng.timings["full/beam_alm_s"])
        t0 = time.perf_counter()
        g = eng.convolve_pointing(ptg)["full"]
        interp.append(time.perf_counter() - t0)
    peak = rss_mib()
    if from_pattern:
        np.save(work / "out_ours_from_pattern.npy", g)
    elif hint:
        np.save(work / "out_ours_long_hint.npy", g)
    else:
        shifted = ptg.copy()
        shifted[:, 2] += np.pi
        np.save(work / "out_ours.npy", g)
        np.save(work / "out_ours_psi_pi.npy", eng.convolve_pointing(shifted, check=False)["full"])
    return {"status": "ok", "setup_s": best(setup), "interpol_s": best(interp), "beam_alm_s": best(blk),
                "b_lk": "computed from the pattern" if from_pattern else "given (the peers' array)",
                "npoints_hint": int(hint or ptg.shape[0]),
                "peak_rss_mib": peak, "added_rss_mib": peak - base, "norm": eng.norm}


def ring_samples(days: float) -> int:
    """Samples of the default PlanckScan's first detector over ``days`` days (the ring-set mission's N)."""
    from dataclasses import replace

    from gsc_harmonic.scan.planck import PlanckScan

    return int(replace(PlanckScan(), mission_duration=float(days) * DAY_S).n_samples)


def engine_ours_rings(work: Path, lmax: int, kmax: int, eps: float, nthreads: int, repeat: int,
                      days: float, n_check: int, chunk_periods: int = 256) -> dict:
    """stream_mission, maps only, ring sets, ``days`` of the first detector with the peers' b_lk; then
    the ring-set TOD of the periods covering the first ``n_check`` samples (a second, untimed mission)."""
    from dataclasses import replace

    from gsc_harmonic.beams.reference import ReferencePattern
    from gsc_harmonic.beams.regions import split_regions
    from gsc_harmonic.config import MissionConfig
    from gsc_harmonic.convolve.harmonic import HarmonicEngine, HarmonicSettings
    from gsc_harmonic.pipeline.mission import (
        mission_npoints,
        read_signal,
        stream_mission,
    )
    from gsc_harmonic.scan.planck import PlanckScan
    from gsc_harmonic.sky.base import Sky

    sky_alm, blm = np.load(work / "sky.npy"), np.load(work / "blm.npy")
    sky = Sky(alm=sky_alm, name="galaxy30")
    region = split_regions(ReferencePattern(), (), names=["full"])
    st = HarmonicSettings(lmax=lmax, kmax=kmax, epsilon=eps, precision="float64", nthreads=nthreads)
    full = PlanckScan()
    det = full.detectors[0]
    scan = replace(full, mission_duration=float(days) * DAY_S, detectors=(det,))
    if not scan.phases_repeat:
        raise ValueError(f"PlanckScan default: phases do not repeat (samples per spin {scan.samples_per_spin_float})")
    hint = mission_npoints(scan, True)
    opts = MissionConfig(ring_set_reuse=True, write_tod=False, chunk_periods=int(chunk_periods))
    base = rss_mib("VmRSS")
    setup, stream, stages = [], [], []
    for _ in range(repeat):
        eng = res = None
        t0 = time.perf_counter()
        eng = HarmonicEngine(sky, region, st, npoints=hint, beam_alm={"full": blm})
        setup.append(time.perf_counter() - t0)
        res = stream_mission(scan, eng, work / "rings.h5", options=opts, progress=False, nthreads=nthreads)
        stream.append(res.timings["total_s"])
        stages.append({k: res.timings[k] for k in ("pointing_s", "interpol_s", "maps_s", "write_s", "commit_s")})
    peak = rss_mib()
    if res.layout != "ring_set" or not res.complete:
        raise RuntimeError(f"ring-set mission: layout {res.layout!r}, complete {res.complete}")
    # agreement: the first periods again, with their ring-set TOD (float64), the same engine
    periods = min(scan.n_periods, -(-int(n_check) // int(scan.samples_per_period)))
    chk = replace(scan, mission_duration=periods * scan.pointing_period)
    stream_mission(chk, eng, work / "rings_check.h5", progress=False, nthreads=nthreads,
                   options=MissionConfig(ring_set_reuse=True, write_tod=True, tod_precision="float64"))
    m = min(int(n_check), chk.n_samples)
    np.save(work / "out_ours_rings.npy", read_signal(work / "rings_check.h5", det.name, "full", 0, m))
    n = res.samples // len(res.detectors)
    i = int(np.argmin(stream))
    return {"status": "ok", "days": float(days), "detector": det.name, "n_samples": int(n),
                "computed_samples": int(res.computed_samples), "layout": res.layout, "npoints_hint": int(hint),
                "setup_s": best(setup), "stream_s": best(stream), "stream_stages_s": stages[i],
                "samples_per_s": n / (best(setup) + best(stream)), "peak_rss_mib": peak,
                "added_rss_mib": peak - base, "norm": eng.norm, "check_periods": int(periods),
                "chunk_periods": int(chunk_periods)}


def engine_ducc0(work: Path, lmax: int, kmax: int, eps: float, nthreads: int, repeat: int) -> dict:
    """Bare ducc0: Interpolator on the given a_lm and b_lk, then interpol (output in J sr K)."""
    import ducc0

    sky_alm, blm, ptg = _load(work)
    base = rss_mib("VmRSS")
    setup, interp = [], []
    for _ in range(repeat):
        it = None
        t0 = time.perf_counter()
        it = ducc0.totalconvolve.Interpolator(sky=sky_alm[None], beam=blm[None], separate=False, lmax=lmax,
                                              kmax=kmax, epsilon=eps, nthreads=nthreads, npoints=ptg.shape[0])
        setup.append(time.perf_counter() - t0)
        t0 = time.perf_counter()
        out = it.interpol(ptg)[0]
        interp.append(time.perf_counter() - t0)
    peak = rss_mib()
    np.save(work / "out_ducc0.npy", out)
    return {"status": "ok", "setup_s": best(setup), "interpol_s": best(interp), "peak_rss_mib": peak,
                "added_rss_mib": peak - base}


def _toast_data(ptg: np.ndarray):
    """A TOAST Data with one satellite observation whose boresight is the frame of each pointing."""
    import astropy.units as u
    import toast
    from astropy.table import Column, QTable
    from toast.instrument import Focalplane, SpaceSite, Telescope
    from toast.observation import default_values as defaults

    from gsc_harmonic.scan.quaternions import pointing_to_quaternion

    n = ptg.shape[0]
    q = pointing_to_quaternion(ptg)  # (w, x, y, z) of R = Rz(phi) Ry(theta) Rz(psi); TOAST stores (x, y, z, w)
    qt = np.ascontiguousarray(np.concatenate([q[:, 1:], q[:, :1]], axis=-1))
    det = QTable([Column(name="name", data=["d0"]), Column(name="quat", data=[np.array([0.0, 0.0, 0.0, 1.0])]),
                  Column(name="pol_leakage", data=[0.0]), Column(name="psi_pol", data=[0.0] * u.rad),
                  Column(name="pol_angle", data=[0.0] * u.rad), Column(name="fwhm", data=[33.0] * u.arcmin)])
    tele = Telescope("t", focalplane=Focalplane(detector_data=det, sample_rate=32.5 * u.Hz), site=SpaceSite("L2"))
    comm = toast.Comm()
    data = toast.Data(comm)
    ob = toast.Observation(comm, tele, n_samples=n, name="obs")
    ob.shared.create_column(defaults.times, shape=(n,), dtype=np.float64)
    ob.shared.create_column(defaults.shared_flags, shape=(n,), dtype=np.uint8)
    ob.shared.create_column(defaults.boresight_radec, shape=(n, 4), dtype=np.float64)
    ob.shared[defaults.times].set(np.arange(n) / 32.5, offset=(0,), fromrank=0)
    ob.shared[defaults.shared_flags].set(np.zeros(n, np.uint8), offset=(0,), fromrank=0)
    ob.shared[defaults.boresight_radec].set(qt, offset=(0, 0), fromrank=0)
    data.obs.append(ob)
    return data


def engine_toast(work: Path, lmax: int, kmax: int, eps: float, nthreads: int, repeat: int,
                 fwhm_arcmin: float = 0.0, small: bool = False) -> dict:
    """TOAST 3 SimTotalconvolve (phi wrapped to [0, 2 pi) in a subclass); its conv / interpol timers kept."""
    import astropy.units as u
    import toast.ops

    timers: dict[str, float] = {}

    class WrappedPhi(toast.ops.SimTotalconvolve):
        """SimTotalconvolve handing ducc0 phi in [0, 2 pi) (TOAST's to_iso_angles gives (-pi, pi])."""

        def get_pointing(self, data, det, verbose):
            theta, phi, psi, psi_pol = super().get_pointing(data, det, verbose)
            return theta, np.mod(phi, 2.0 * np.pi), psi, psi_pol

        def conv_and_interpol(self, skycomp, beamcomp, lmax, mmax, pnt, nthreads, t_conv, t_inter):
            res = super().conv_and_interpol(skycomp, beamcomp, lmax, mmax, pnt, nthreads, t_conv, t_inter)
            timers["setup_s"], timers["interpol_s"] = t_conv.seconds(), t_inter.seconds()
            return res

    _, _, ptg = _load(work, small=small)
    data = _toast_data(ptg)
    op = WrappedPhi(detector_pointing=toast.ops.PointingDetectorSimple(), sky_file=str(work / "sky.fits"),
                    beam_file=str(work / "beam.fits"), dxx=False, pol=False, epsilon=eps,
                    fwhm=fwhm_arcmin * u.arcmin, det_data="conv")
    base = rss_mib("VmRSS")
    total, setup, interp = [], [], []
    for _ in range(repeat):
        if "conv" in data.obs[0].detdata:  # the operator adds to det_data
            data.obs[0].detdata["conv"][:] = 0.0
        t0 = time.perf_counter()
        op.apply(data)
        total.append(time.perf_counter() - t0)
        setup.append(timers["setup_s"])
        interp.append(timers["interpol_s"])
    peak = rss_mib()
    out = np.array(data.obs[0].detdata["conv"]["d0"], dtype=np.float64)
    np.save(work / ("out_toast_fwhm4.npy" if small else "out_toast.npy"), out)
    return {"status": "ok", "operator_s": best(total), "setup_s": best(setup), "interpol_s": best(interp),
                "peak_rss_mib": peak, "added_rss_mib": peak - base, "oversampling": op.oversampling_factor,
                "n_samples": int(ptg.shape[0]), "threads": os.environ.get("OMP_NUM_THREADS")}


def engine_litebird(work: Path, lmax: int, kmax: int, eps: float, nthreads: int, repeat: int,
                    e2g: bool = False) -> dict:
    """litebird_sim.add_convolved_sky, double precision; its Interpolator timed through a thin proxy."""
    import ducc0
    import litebird_sim as lbs
    from litebird_sim import beam_convolution as bc

    timers: dict[str, float] = {}

    class TimedInterpolator:
        """Stands in for ducc0's Interpolator inside litebird_sim: the same object, timed."""

        def __init__(self, **kw):
            t0 = time.perf_counter()
            self._it = ducc0.totalconvolve.Interpolator(**kw)
            timers["setup_s"] = time.perf_counter() - t0

        def interpol(self, ptg):
            t0 = time.perf_counter()
            res = self._it.interpol(ptg)
            timers["interpol_s"] = time.perf_counter() - t0
            return res

    bc.Interpolator = TimedInterpolator
    sky_alm, blm, ptg = _load(work, small=e2g)
    frame = lbs.CoordinateSystem.Galactic if e2g else lbs.CoordinateSystem.Ecliptic
    if e2g:  # ecliptic pointings, galactic sky: litebird_sim rotates the pointings (and psi) itself
        ptg = np.load(work / "ptg_e.npy")
    sky = lbs.SphericalHarmonics(values=sky_alm[None], lmax=lmax, coordinates=frame)
    beam = lbs.SphericalHarmonics(values=blm[None], lmax=lmax, mmax=kmax)
    par = lbs.BeamConvolutionParameters(lmax=lmax, mmax=kmax, single_precision=False, epsilon=eps)
    tod = np.zeros((1, ptg.shape[0]))
    base = rss_mib("VmRSS")
    total, setup, interp = [], [], []
    for _ in range(repeat):
        tod[:] = 0.0
        t0 = time.perf_counter()
        lbs.add_convolved_sky(tod, ptg[None], sky, beam, convolution_params=par, nthreads=nthreads)
        total.append(time.perf_counter() - t0)
        setup.append(timers["setup_s"])
        interp.append(timers["interpol_s"])
    peak = rss_mib()
    np.save(work / ("out_litebird_sim_e2g.npy" if e2g else "out_litebird_sim.npy"), tod[0])
    return {"status": "ok", "operator_s": best(total), "setup_s": best(setup), "interpol_s": best(interp),
                "peak_rss_mib": peak, "added_rss_mib": peak - base, "n_samples": int(ptg.shape[0])}


# --------------------------------------------------------------------------- agreement, table, main

def agreement(work: Path, norm: float, engines: dict) -> dict:
    """max |peer mapped - ours| / max |ours| per peer, with the mapping named."""
    ours = np.load(work / "out_ours.npy")
    ours_pi = np.load(work / "out_ours_psi_pi.npy")
    peak = float(np.abs(ours).max())
    out = {}

    def rel(a, b):
        return float(np.abs(a - b).max() / peak)

    for name, e in engines.items():
        f = work / f"out_{name}.npy"
        if name == "ours" or e.get("status") != "ok" or not f.exists():
            continue
        if name in ("ours_rings", "ours_from_pattern", "ours_long_hint"):  # already G (ring sets: expanded)
            g = np.load(f)
            what = {"ours_rings": "ring-set time line (read_signal) of the first periods",
                    "ours_from_pattern": "G with the b_lk and norm from the pattern's own quadrature",
                    "ours_long_hint": "G from the interpolator built for the ring-set mission's N"}[name]
            out[name] = {"mapping": f"{what}, as it is", "max_rel": rel(g, ours[: g.size]), "n_samples": int(g.size)}
            continue
        g = np.load(f) / norm
        ref, ref_pi = ours[: g.size], ours_pi[: g.size]
        if name.startswith("toast"):
            out[name] = {"mapping": "G(theta, phi, psi + pi) = output / N", "max_rel": rel(g, ref_pi),
                             "unmapped_max_rel": rel(g, ref), "n_samples": int(g.size)}
        else:
            out[name] = {"mapping": "G = output / N", "max_rel": rel(g, ref), "n_samples": int(g.size)}
    return out


def extrapolate(engines: dict, n_measured: int) -> dict:
    """Every engine of :data:`EXTRAPOLATED` at the ring-set mission's N: set-up + N / interpolation rate."""
    rings = engines.get("ours_rings", {})
    if rings.get("status") != "ok":
        return {}
    n = int(rings["n_samples"])
    rows = {}
    for name in EXTRAPOLATED:
        e = engines.get(name, {})
        if e.get("status") != "ok":
            continue
        ns = int(e.get("n_samples", n_measured))
        t = e["setup_s"] + e["interpol_s"] * n / ns
        rows[name] = {"EXTRAPOLATED_s": t, "EXTRAPOLATED_samples_per_s": n / t, "measured_samples": ns}
    out = {"n_samples": n, "days": rings["days"], "ours_rings_samples_per_s": rings["samples_per_s"],
           "method": "EXTRAPOLATED from the --samples run: set-up + N x (interpolation s / measured samples); "
                     "pointing generation and the memory of N samples left out (upper bounds on the peers' "
                     "rates); ours_rings measured, not extrapolated", "engines": rows}
    peers = [k for k in FULL_PEERS if k in rows]
    if peers:
        fastest = max(peers, key=lambda k: rows[k]["EXTRAPOLATED_samples_per_s"])
        out["fastest_peer"] = fastest
        out["ratio_ours_rings_to_fastest_peer"] = rings["samples_per_s"] / rows[fastest]["EXTRAPOLATED_samples_per_s"]
    return out


def print_table(res: dict) -> None:
    """The results table (docs/performance.md, the peers), then the ring-set mission against the others at its N."""
    n = res["inputs"]["n_samples"]
    print(f"{'engine':<18}{'set-up s':>10}{'interp s':>10}{'interp Ms/s':>12}{'total Ms/s':>12}"
          f"{'added RSS MiB':>15}{'max|d|/peak':>13}")
    for name, e in res["engines"].items():
        agree = res["agreement"].get(name, {})
        if e.get("status") != "ok":
            print(f"{name:<18}{e.get('status')}")
            continue
        if name == "ours_rings":
            continue
        ns = e.get("n_samples", n)
        total = e.get("operator_s", e["setup_s"] + e["interpol_s"])
        a = agree.get("max_rel")
        print(f"{name:<18}{e['setup_s']:>10.2f}{e['interpol_s']:>10.2f}{ns / e['interpol_s'] / 1e6:>12.2f}"
              f"{ns / total / 1e6:>12.2f}{e['added_rss_mib']:>15.0f}{'' if a is None else f'{a:.1e}':>13}")
    ext, rings = res.get("extrapolated", {}), res["engines"].get("ours_rings", {})
    if not ext:
        return
    a = res["agreement"].get("ours_rings", {})
    print(f"\nat N = {ext['n_samples']:.4g} samples ({ext['days']:g} days, one detector): ours_rings MEASURED, "
          "the others EXTRAPOLATED (set-up + N / interpolation rate)")
    print(f"{'engine':<18}{'set-up s':>10}{'N-run s':>10}{'total Ms/s':>12}{'added RSS MiB':>15}{'max|d|/peak':>13}")
    agree = "" if a.get("max_rel") is None else f"{a['max_rel']:.1e}"
    print(f"{'ours_rings':<18}{rings['setup_s']:>10.2f}{rings['stream_s']:>10.2f}"
          f"{rings['samples_per_s'] / 1e6:>12.2f}{rings['added_rss_mib']:>15.0f}{agree:>13}  measured, "
          f"{rings['computed_samples']:.3g} pointings interpolated")
    for name, r in ext["engines"].items():
        e = res["engines"][name]
        print(f"{name:<18}{e['setup_s']:>10.2f}{r['EXTRAPOLATED_s'] - e['setup_s']:>10.1f}"
              f"{r['EXTRAPOLATED_samples_per_s'] / 1e6:>12.2f}{'':>15}{'':>13}  EXTRAPOLATED")
    if "fastest_peer" in ext:
        print(f"ours_rings / fastest peer ({ext['fastest_peer']}, EXTRAPOLATED): "
              f"{ext['ratio_ours_rings_to_fastest_peer']:.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=2_000_000, help="samples of the scan (default 2e6)")
    ap.add_argument("--small", type=int, default=100_000, help="samples of the agreement-only variants")
    ap.add_argument("--lmax", type=int, default=383)
    ap.add_argument("--kmax", type=int, default=32)
    ap.add_argument("--epsilon", type=float, default=1e-5)
    ap.add_argument("--nthreads", type=int, default=0, help="threads of every engine (0: all cores)")
    ap.add_argument("--repeat", type=int, default=3, help="timings are the fastest of this many")
    ap.add_argument("--ring-days", type=float, default=365.25, help="days of the ours_rings mission (default a year)")
    ap.add_argument("--ring-chunk-periods", type=int, default=256,
                    help="mission.chunk_periods of ours_rings (docs/mission.md: 256 for ring sets, 24 the default)")
    ap.add_argument("--engines", default=",".join(ALL_ENGINES), help="comma-separated subset of " + ",".join(ALL_ENGINES))
    ap.add_argument("--workdir", type=Path, default=None, help="inputs and outputs (default: a temporary directory)")
    ap.add_argument("--label", default="", help="a note stored with the results, e.g. 'shared machine, provisional'")
    ap.add_argument("--json", type=Path, default=Path("validate-out/benchmark_peers.json"))
    args = ap.parse_args()
    nthreads = args.nthreads or os.cpu_count() or 1
    os.environ["OMP_NUM_THREADS"] = str(nthreads)  # TOAST and litebird_sim read it; the children inherit it
    names = [e for e in args.engines.split(",") if e]
    bad = [e for e in names if e not in ALL_ENGINES]
    if bad or "ours" not in names:
        ap.error(f"--engines: unknown {bad} or 'ours' missing (known: {', '.join(ALL_ENGINES)})")
    tmp = None if args.workdir else tempfile.TemporaryDirectory(prefix="gsc_peers_")
    work = Path(args.workdir or tmp.name)
    work.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    inputs = prepare_inputs(work, args.lmax, args.kmax, args.samples, args.small, nthreads)
    inputs.update(lmax=args.lmax, kmax=args.kmax, epsilon=args.epsilon, nthreads=nthreads, repeat=args.repeat,
                  prepare_s=time.perf_counter() - t0, sky="galaxy30 (nside 128, smoothed 1.2 deg)")
    common = (work, args.lmax, args.kmax, args.epsilon, nthreads)
    runs = {"ours": (engine_ours, common + (args.repeat,)), "ducc0": (engine_ducc0, common + (args.repeat,)),
            "ours_from_pattern": (engine_ours, common + (args.repeat, True)),
            "ours_long_hint": (engine_ours, common + (args.repeat, False, ring_samples(args.ring_days))),
            "ours_rings": (engine_ours_rings, common + (args.repeat, args.ring_days, args.samples,
                                                        args.ring_chunk_periods)),
            "toast": (engine_toast, common + (args.repeat,)),
            "toast_fwhm4": (engine_toast, common + (1, 4.0, True)),
            "litebird_sim": (engine_litebird, common + (args.repeat,)),
            "litebird_sim_e2g": (engine_litebird, common + (1, True))}
    engines = {}
    for name in names:
        pkg = PEERS.get(name)
        if pkg and importlib.util.find_spec(pkg) is None:
            engines[name] = {"status": f"{pkg}: not installed (pip install '.[peers]')"}
        else:
            fn, fargs = runs[name]
            engines[name] = run_in_child(fn, *fargs)
        print(f"{name}: {engines[name].get('status')}", flush=True)
    res = {"benchmark": "peers", "date": datetime.datetime.now().isoformat(timespec="seconds"), "label": args.label,
               "machine": machine_info(), "command": " ".join([Path(sys.executable).name] + sys.argv),
               "inputs": inputs, "engines": engines, "agreement": agreement(work, inputs["norm"], engines),
               "extrapolated": extrapolate(engines, args.samples)}
    if engines["ours"].get("status") == "ok":
        inputs["ours_norm_rel_to_quadrature"] = engines["ours"]["norm"] / inputs["norm"] - 1.0
    print_table(res)
    for name, a in res["agreement"].items():
        extra = f", unmapped {a['unmapped_max_rel']:.2e}" if "unmapped_max_rel" in a else ""
        print(f"agreement {name}: {a['mapping']}: {a['max_rel']:.2e} of peak ({a['n_samples']} samples){extra}")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    write_json(args.json, res)
    print(f"wrote {args.json}")
    if tmp is not None:
        tmp.cleanup()


if __name__ == "__main__":
    main()
