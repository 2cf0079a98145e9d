"""Peak memory of a run, predicted from its configuration, and the check that refuses a run that cannot fit.

:func:`run_memory` walks the stages of a run in the order the pipeline runs them and
adds up, for each stage, the arrays alive in it; the predicted peak is the largest
stage, and :class:`MemoryEstimate` lists its components with the configuration keys
that drive each.  The ``gsc-harmonic run`` check (:func:`check_run_memory`: the peak
must stay within :data:`HEADROOM` of the available memory) and the ``gsc-harmonic plan``
report both use it, so they cannot disagree.

Paper run (``scan.preset = "paper"``, N = n_spin x n_samples samples, D detectors, R regions):

* pointing: the beam frames (N, 3, 3) and the (theta, phi, psi) pointing, float64, with
  the scratch of their construction (216 B per sample at the peak);
* then frames, pointing and the RING pixels (104 B per sample) stay alive while the
  regions' integrals are computed (ring quadrature: nodes x bytes per node), the sky is
  built (bytes per sky pixel, per source), several detectors get their own frames and
  pointing (96 B per sample each) and the engine expands each region (its b_lk quadrature);
* interpolation: every region's ``ducc0`` interpolator (the cube and the a_lm / b_lk,
  :func:`gsc_harmonic.planner.cost.predict_memory`: ducc0's own ``ConvolverPlan`` at the
  run's ``npoints``), one float64 stream per region and detector, ducc0's scratch per call;
* maps: the streams binned (and the I, Q, U normal equations of a polarized run) at
  ``output.nside``; writing: the pointing, pixels and streams with ``tod.h5``'s copies
  and the figures.

Mission (``scan.preset = "planck"``): the same regions, sky and interpolators, then per
chunk (``pipeline.mission.chunking.ChunkPlan``: ``mission.chunk_periods`` pointing
periods of every detector) the pointing buffers (a time line's two: a chunk's and the
next one's), two chunks' streams (the one being written and the next), the binning's
scratch and three copies of the running state (old, increment, new).

The bytes per sample, node and pixel in :data:`BYTES` were measured (peak resident set
above the import baseline, ``/proc/self/status`` VmHWM) stage by stage and checked end
to end with ``validate/measure_run_memory.py``, which runs ``gsc-harmonic run`` at two
sizes of each kind of run and requires the prediction within a factor 1.5 of the
measured peak (it was within 13 % for every case when measured).  Runs of ~1e6 samples
carry up to ~0.1 GiB of allocator slack on top (glibc keeps freed arrays below 32 MiB).
Not counted: MPI (each rank holds at least the serial run's pointing) and the direct
engine's own scratch.
"""
from __future__ import annotations

import inspect
import os
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..beams.base import Pattern
from ..beams.quadrature import ring_quadrature
from ..beams.reference_files import (
    FAR_DTHETA_DEG,
    INTERMEDIATE_DTHETA_DEG,
    INTERMEDIATE_THETA_MAX_DEG,
    REFERENCE_COVERAGE_DEG,
)
from ..beams.regions import Region, split_regions
from ..config import RunConfig
from ..convolve.harmonic import HarmonicEngine, HarmonicSettings
from ..io.maps_fits import fits_has_qu_columns
from ..pipeline.mission import mission_npoints
from ..pipeline.mission.chunking import ChunkPlan
from ..pipeline.mission.one_pass import one_pass_bytes
from ..pipeline.paper_run import build_patterns, harmonic_settings
from ..pipeline.polarization import is_polarized
from ..scan.from_config import scan_from_config
from ..sky.fits import check_fits_sky_file
from ..sky.galaxy import MODEL_BLOCK_PIXELS
from .cost import predict_memory

__all__ = [
    "BYTES",
    "FITS_BYTES_PER_PIXEL",
    "GALAXY_BLOCKED_BYTES",
    "GIB",
    "HEADROOM",
    "MIB",
    "SKY_BYTES_PER_PIXEL",
    "MemoryEstimate",
    "RunMemoryError",
    "available_memory_bytes",
    "check_run_memory",
    "format_bytes",
    "memory_budget",
    "refusal",
    "run_memory",
    "run_memory_bytes",
    "run_regions",
    "stage_table",
]

GIB = float(1 << 30)
MIB = float(1 << 20)
#: Fraction of the machine's available memory a run may plan to use (the rest: the allocator's
#: slack, the interpreter, what other processes take meanwhile).
HEADROOM = 0.9

#: Measured bytes (validate/measure_run_memory.py, numpy 2 / ducc0 0.42 / healpy, x86_64 Linux).
BYTES: dict[str, float] = {
    "frame": 72.0,                 # a beam frame (3, 3) float64, per sample
    "pointing": 24.0,              # theta, phi, psi float64, per sample
    "pixel": 8.0,                  # int64 RING pixel, per sample
    "pointing_scratch": 120.0,     # frames_to_euler's temporaries with the frames alive (peak 216 B / sample)
    "stream": 8.0,                 # one float64 value, per sample, region and detector
    "interp_scratch": 8.0,         # ducc0's per-call index arrays, per sample of a call (float64)
    "interp_scratch_f32": 24.0,    # float32: the pointing cast (12 B), its output (4 B) and the index arrays
    "write_copy": 24.0,            # tod.h5's contiguous copies of theta, phi, psi, per sample
    "pol_bin": 56.0,               # pixels, psi, cos 2psi, sin 2psi and a product, per sample (polarized)
    "pol_bin_region": 8.0,         # each region's concatenated stream, per sample (polarized)
    "coadd_detector": 16.0,        # coadd of several detectors: the stacked pixels, per sample and detector
    "mission_buffer": 32.0,        # a time line's pointing (24 B) and pixel (8 B) buffer, per sample
    "mission_ring": 56.0,          # a ring set's pointing: per-detector parts, their concatenation and pixels
    "node": 112.0,                 # ring quadrature of a gridded pattern (GRASP), per node (intensity)
    "node_pol": 144.0,             # the same with the Stokes Q, U (polarized b_lk)
    "node_analytic": 64.0,         # ring quadrature of an analytic pattern, per node
    "figures": 160.0 * MIB,        # matplotlib with the run's figures (fixed; measured 109, polarized 146 MiB)
}
#: Peak bytes per sky pixel while a built-in sky is made (its map and the generator's scratch; measured at
#: nside 64 and 256: galaxy30 701-761, galaxy30_pol 1250-1273, cmb_pol 62-92, the schematic skies 50-54)
SKY_BYTES_PER_PIXEL: dict[str, float] = {"galaxy30": 720.0, "galaxy30_pol": 1300.0, "cmb_pol": 100.0,
                                         "spot_ngp": 72.0, "slab_ecliptic": 72.0, "slab_galactic": 72.0}
#: ... and of a FITS sky (read as float64, checked, its a_lm), per pixel and field (measured 34 for T,
#: 95 for T, Q, U at nside 256)
FITS_BYTES_PER_PIXEL = 48.0
#: HarmonicEngine's default samples per ducc0 ``interpol`` call
ENGINE_CHUNK = int(inspect.signature(HarmonicEngine.__init__).parameters["chunk"].default)
#: The quadrature region_integral uses when the regions are built (max_step, nphi)
INTEGRAL_QUADRATURE = (np.radians(0.25), 720)


class RunMemoryError(ValueError):
    """A run refused before it starts: its predicted peak memory exceeds the budget (:func:`memory_budget`)."""


def available_memory_bytes() -> int:
    """Memory available to a new allocation, bytes.

    Returns
    -------
    int
        ``MemAvailable`` of /proc/meminfo, else the free pages (``os.sysconf``), else 0.
    """
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return int(os.sysconf("SC_AVPHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return 0


def memory_budget(limit_bytes: int | None = None) -> tuple[int, str]:
    """Bytes a run may use, and how that was decided (for messages).

    Parameters
    ----------
    limit_bytes : int, optional
        An explicit limit, bytes (used as it is).  Default: :data:`HEADROOM` of the machine's
        :func:`available_memory_bytes`.

    Returns
    -------
    tuple
        (bytes, text such as ``"90 % of the 22.0 GiB available"``).
    """
    if limit_bytes is not None:
        return int(limit_bytes), f"the limit {format_bytes(limit_bytes)}"
    have = available_memory_bytes()
    return int(HEADROOM * have), f"{HEADROOM:.0%} of the {format_bytes(have)} available"


def format_bytes(nbytes: float) -> str:
    """Bytes as text in TiB, GiB or MiB (one decimal)."""
    if nbytes >= 1024 * GIB:
        return f"{nbytes / (1024 * GIB):.1f} TiB"
    return f"{nbytes / GIB:.1f} GiB" if nbytes >= GIB else f"{nbytes / MIB:.1f} MiB"


_size = format_bytes  # the name the planner's other modules use


@dataclass(frozen=True)
class MemoryEstimate:
    """Predicted peak memory of a run: the largest stage and what is alive in it.

    Attributes
    ----------
    total : int
        Predicted peak, bytes above the interpreter's import baseline.
    stage : str
        The stage at the peak (``"pointing"``, ``"pattern quadrature"``, ``"sky"``,
        ``"interpolation"``, ``"maps"``, ``"writing"``, ``"mission chunk"``, ...).
    components : dict
        Name -> bytes of what is alive at the peak (they add up to ``total``).
    drivers : dict
        Name -> the configuration keys and values that set that component's size.
    stages : dict
        Every stage's total, bytes.
    parts : dict
        Every stage's components (name -> bytes), by stage.
    """

    total: int
    stage: str
    components: dict[str, int]
    drivers: dict[str, str] = field(default_factory=dict)
    stages: dict[str, int] = field(default_factory=dict)
    parts: dict[str, dict[str, int]] = field(default_factory=dict, repr=False)

    def without_interpolators(self) -> tuple[int, int]:
        """(peak of the run without its interpolators and a_lm, what the engine's stage holds besides them), bytes.

        The first is what no (lmax, kmax) can reduce; the interpolators may use at most the
        memory that the second leaves.
        """
        rest = {k: sum(v for c, v in p.items() if c not in ("interpolators", "a_lm")) for k, p in self.parts.items()}
        engine = [rest[k] for k, p in self.parts.items() if "interpolators" in p]
        return max(rest.values(), default=0), max(engine, default=0)

    @property
    def largest(self) -> str:
        """The largest component at the peak."""
        return max(self.components, key=self.components.get)

    def describe(self, n: int = 3) -> str:
        """The ``n`` largest components, largest first, grouped by driver: ``"<driver>: <name> <size>, ...; ..."``."""
        names = [k for k in sorted(self.components, key=self.components.get, reverse=True)[:n]
                 if self.components[k] > 0]
        groups: dict[str, list[str]] = {}
        for k in names:
            groups.setdefault(self.drivers.get(k, ""), []).append(f"{k} {format_bytes(self.components[k])}")
        return "; ".join(f"{drv + ': ' if drv else ''}{', '.join(parts)}" for drv, parts in groups.items())


_FEWER = "fewer samples (scan.n_spin, scan.n_samples)"
_CHUNK = "a smaller mission.chunk_periods"
#: what to change when a component is the largest at the peak
_HINTS = {
    "beam frames": _FEWER, "pointing": _FEWER, "pointing scratch": _FEWER, "pixels": _FEWER,
    "streams": "fewer samples or detectors", "detector copies": "fewer detectors (scan.detector_names)",
    "interpolators": "cheaper engine.lmax / engine.kmax ('gsc-harmonic plan' chooses them) or "
                     "engine.precision = \"float32\"",
    "pattern quadrature": "a smaller engine.lmax or a coarser pattern grid",
    "pattern integrals": "a coarser pattern grid",
    "sky scratch": "a smaller sky.nside", "maps": "a smaller output.nside", "running maps": "a smaller output.nside",
    "pointing buffers": _CHUNK, "chunk streams": _CHUNK, "binning scratch": _CHUNK,
}


def _npix_sky(cfg: RunConfig) -> tuple[int, int, str]:
    """(pixels, fields, driver text) of the configured sky: a built-in one's map or a FITS file's table."""
    src = cfg.sky.source
    if src in SKY_BYTES_PER_PIXEL:
        ncomp = 3 if src in ("galaxy30_pol", "cmb_pol") else 1
        return 12 * cfg.sky.nside ** 2, ncomp, f"sky.source = {src!r} at sky.nside = {cfg.sky.nside}"
    fields = check_fits_sky_file(src)
    ncomp = 3 if (len(fields) >= 3 and fits_has_qu_columns(src)) else 1
    return int(fields[0].n_values), ncomp, f"sky.source = {src!r} ({fields[0].n_values} pixels)"


def _quadrature(regions: Sequence[Region], settings: Sequence[HarmonicSettings] | None,
                sky_pol: bool) -> tuple[tuple[int, str], tuple[int, str]]:
    """Peak bytes of the regions' ring quadratures, and which region: (integrals, b_lk).

    The integrals are made when the regions are built (:data:`INTEGRAL_QUADRATURE`, intensity),
    the b_lk by the engine (steps <= pi / (2 (lmax + 1)), >= 2 kmax + 2 azimuths; with the
    Stokes Q, U for a polarized region of a polarized sky); ``settings`` None: no b_lk.
    """
    out = []
    for case in ("integral", "b_lk"):
        best, what = 0, ""
        for i, r in enumerate(regions):
            if case == "integral":
                (step, nphi), pol = INTEGRAL_QUADRATURE, False
            elif settings is None:
                continue
            else:
                st = settings[i]
                step, nphi = min(np.radians(0.25), np.pi / (2.0 * (st.lmax + 1))), max(720, 2 * st.kmax + 2)
                pol = sky_pol and r.polarized
            q = ring_quadrature(r.theta_lo, r.theta_hi, breaks=r.breaks, max_step=step, order=8, nphi=nphi)
            analytic = getattr(r.pattern, "source", None) is None
            nodes = q.theta.size * int(nphi)
            per = BYTES["node_analytic"] if analytic else BYTES["node_pol" if pol else "node"]
            if nodes * per > best:
                keys = "its pattern grid" + (", engine.lmax / engine.kmax" if case == "b_lk" else "")
                best, what = int(nodes * per), f"region {r.name}: {q.theta.size} rings x {nphi} azimuths ({keys})"
        out.append((best, what))
    return out[0], out[1]


def _interpolators(regions: Sequence[Region], settings: Sequence[HarmonicSettings], npoints: int,
                   sky_pol: bool) -> tuple[int, int, str]:
    """(cube bytes, a_lm bytes, driver) of every region's interpolator (the engine keeps all alive).

    The cube and a_lm bytes are :func:`~gsc_harmonic.planner.cost.predict_memory`'s (the plan's
    table); a polarized region of a polarized sky has T, E, B a_lm and one cube (``separate=False``).
    """
    cubes, alms, worst = 0, 0, ("", -1)
    for r, st in zip(regions, settings):
        ncomp = 3 if (sky_pol and r.polarized) else 1
        cube, alm = predict_memory(st.lmax, st.kmax, st.epsilon, st.precision, max(int(npoints), 1), int(st.nthreads))
        cubes += cube
        alms += ncomp * alm
        if cube > worst[1]:
            text = (f"region {r.name}: engine.lmax = {st.lmax}, engine.kmax = {st.kmax}, "
                    f"epsilon {st.epsilon:.0e} {st.precision}, npoints {npoints:.3g}")
            worst = (text, cube)
    return cubes, alms, worst[0]


def _stage(stages: dict[str, dict[str, int]], name: str, parts: dict[str, float]) -> None:
    """Record stage ``name`` with its non-zero ``parts`` (component name -> bytes)."""
    stages[name] = {k: int(v) for k, v in parts.items() if v}


def _paper_stages(cfg: RunConfig, regions: Sequence[Region], settings: Sequence[HarmonicSettings] | None,
                  drivers: dict[str, str]) -> dict[str, dict[str, int]]:
    """Stages of a paper run (module docstring), each a dict of the arrays alive in it."""
    b = BYTES
    n = int(cfg.scan.n_spin) * int(cfg.scan.n_samples)
    dets = cfg.scan.detectors()
    d, nreg = len(dets), len(regions)
    npix_sky, ncomp, sky_txt = _npix_sky(cfg)
    pol = is_polarized(ncomp == 3, np.radians([x.psi_pol_deg for x in dets]))
    npix = 12 * cfg.output.nside ** 2
    samples = f"scan.n_spin x scan.n_samples = {n:.3g} samples"
    drivers.update({k: samples for k in ("beam frames", "pointing", "pixels", "pointing scratch",
                                         "interpolation scratch", "output copies", "binning scratch")})
    if d > 1:
        drivers.update({k: f"{samples} x {d} detectors (scan.detector_names)"
                        for k in ("detector copies", "interpolation scratch", "output copies", "binning scratch")})
    drivers["streams"] = f"{samples} x {nreg} regions x {d} detector(s)"
    drivers["sky"] = drivers["sky scratch"] = sky_txt
    drivers["maps"] = f"output.nside = {cfg.output.nside}{' (I, Q, U)' if pol else ''}"
    drivers["figures"] = "output.figures = true"
    live = {"beam frames": b["frame"] * n, "pointing": b["pointing"] * n, "pixels": b["pixel"] * n}
    sky = {"sky": 8 * npix_sky * ncomp}
    stages: dict[str, dict[str, int]] = {}
    _stage(stages, "pointing", {"beam frames": live["beam frames"], "pointing": live["pointing"],
                                "pointing scratch": b["pointing_scratch"] * n})
    (integ, drivers["pattern integrals"]), (blk, drivers["pattern quadrature"]) = _quadrature(regions, settings,
                                                                                               ncomp == 3)
    _stage(stages, "pattern integrals", {**live, "pattern integrals": integ})
    _stage(stages, "sky", {**live, "sky scratch": _sky_scratch(cfg, npix_sky, ncomp)})
    copies = (b["frame"] + b["pointing"]) * n * d if d > 1 else 0
    if d > 1:  # the stacked frames are made from a list of per-detector copies
        _stage(stages, "detectors", {**live, **sky, "detector copies": copies + b["frame"] * n * d})
    if settings is not None:
        _stage(stages, "pattern quadrature", {**live, "detector copies": copies, **sky, "pattern quadrature": blk})
    streams = {"streams": b["stream"] * n * nreg * d}
    if settings is not None:
        cubes, alms, drivers["interpolators"] = _interpolators(regions, settings, n * d, ncomp == 3)
        drivers["a_lm"] = "engine.lmax, engine.kmax"
        _stage(stages, "interpolation", {**live, "detector copies": copies, **sky, "interpolators": cubes,
                                         "a_lm": alms, **streams,
                                         "interpolation scratch": _interp_scratch(settings, n * d)})
    maps = {"maps": 8 * npix * (nreg + 1 + ((6 + 6 * nreg + 1) if pol else 0))}
    scratch = b["coadd_detector"] * n * d + streams["streams"] if d > 1 else 0
    if pol:
        scratch = max(scratch, (b["pol_bin"] + b["pol_bin_region"] * nreg) * n * d)
    _stage(stages, "maps", {**live, **streams, "binning scratch": scratch, **maps})
    _stage(stages, "writing", {"pointing": live["pointing"], "pixels": live["pixels"], **streams, **maps,
                               "output copies": b["write_copy"] * n * d,
                               "figures": b["figures"] if cfg.output.figures else 0})
    return stages


#: galaxy30 above nside 256 evaluates its model grid (nside_model = 2 nside) in blocks of
#: ``sky.galaxy.MODEL_BLOCK_PIXELS``: bytes per sky pixel and per pixel of one block, chosen to bound the
#: measured peaks above the import baseline (1.06e9 B at nside 512, 18'; 1.88e9 B at nside 1024, 10'; these
#: constants predict 1.27e9 and 1.96e9)
GALAXY_BLOCKED_BYTES = (72.0, 250.0)


def _sky_scratch(cfg: RunConfig, npix_sky: int, ncomp: int) -> float:
    """Peak bytes while the sky is made (built-in: per pixel and source; FITS: per pixel and field)."""
    if cfg.sky.source == "galaxy30" and npix_sky > 12 * 256**2:
        per_pixel, per_block_pixel = GALAXY_BLOCKED_BYTES
        return per_pixel * npix_sky + per_block_pixel * min(4 * npix_sky, MODEL_BLOCK_PIXELS)
    return SKY_BYTES_PER_PIXEL.get(cfg.sky.source, FITS_BYTES_PER_PIXEL * ncomp) * npix_sky


def _interp_scratch(settings: Sequence[HarmonicSettings], n: int) -> float:
    """ducc0's scratch of one ``interpol`` call over ``n`` samples (the engine's calls hold <= ENGINE_CHUNK)."""
    key = "interp_scratch" if all(s.precision == "float64" for s in settings) else "interp_scratch_f32"
    return BYTES[key] * min(int(n), ENGINE_CHUNK)


def _mission_stages(cfg: RunConfig, regions: Sequence[Region], settings: Sequence[HarmonicSettings],
                    drivers: dict[str, str]) -> dict[str, dict[str, int]]:
    """Stages of a planck-preset mission (module docstring), each a dict of the arrays alive in it."""
    b = BYTES
    scan = scan_from_config(cfg.scan)
    npix_sky, ncomp, sky_txt = _npix_sky(cfg)
    pol = is_polarized(ncomp == 3, [x.psi_pol for x in scan.detectors])
    plan = ChunkPlan.from_scan(scan, cfg.mission, cfg.output.nside, polarized=pol,
                               lmax=max(s.lmax for s in settings))
    nreg, d, npix = len(regions), plan.n_det, plan.npix
    m = plan.n_det * plan.chunk_periods * int(plan.samples_per_spin) if plan.rings else plan.longest_chunk
    slots = min(2, plan.n_chunks)
    per_chunk = (f"mission.chunk_periods = {plan.chunk_periods} pointing periods x {d} detectors = {m:.3g} "
                 f"samples per chunk ({plan.layout})")
    drivers.update({k: per_chunk for k in ("pointing buffers", "chunk streams", "interpolation scratch",
                                           "binning scratch")})
    drivers["sky"] = drivers["sky scratch"] = sky_txt
    drivers["running maps"] = f"output.nside = {cfg.output.nside} x {nreg} regions x {d} detectors"
    sky = {"sky": 8 * npix_sky * ncomp}
    stages: dict[str, dict[str, int]] = {}
    (integ, drivers["pattern integrals"]), (blk, drivers["pattern quadrature"]) = _quadrature(regions, settings,
                                                                                               ncomp == 3)
    _stage(stages, "pattern integrals", {"pattern integrals": integ})
    _stage(stages, "pattern quadrature", {**sky, "pattern quadrature": blk})
    _stage(stages, "sky", {"sky scratch": _sky_scratch(cfg, npix_sky, ncomp)})
    cubes, alms, drivers["interpolators"] = _interpolators(regions, settings,
                                                           mission_npoints(scan, cfg.mission.ring_set_reuse,
                                                                           lmax=max(s.lmax for s in settings)),
                                                           ncomp == 3)
    drivers["a_lm"] = "engine.lmax, engine.kmax"
    # a time line fills two reused buffers; a ring set's pointing is new per chunk (kept by a written chunk)
    buffers = (b["mission_ring"] * m * (slots if cfg.mission.write_pointing else 1) if plan.rings
               else b["mission_buffer"] * m * slots)
    spins = int(plan.fold_spins or 1)
    binned = m if plan.rings else m // spins  # one circle per period where the spins repeat
    if pol:
        scratch = (b["pol_bin"] + b["pol_bin_region"] * nreg) * (binned if (plan.rings or spins > 1) else m // d)
    else:
        scratch = 2 * b["stream"] * binned
    if plan.one_pass:  # no time line: the lanes of sums and the fine circles instead (pipeline.mission.one_pass)
        buffers, slots = 0, 0
        scratch = one_pass_bytes(npix, d, nreg, plan.circles.n_phase, plan.chunk_periods, pol)
        drivers["binning scratch"] = (f"the one-pass stage: lanes of sums at output.nside = {cfg.output.nside}, "
                                      f"fine circles of {plan.chunk_periods} periods x {d} detectors")
    state = 8 * npix * (d * nreg + d + ((6 + 3 * nreg) if pol else 0))  # sums, hits (and I, Q, U sums)
    _stage(stages, "mission chunk", {**sky, "interpolators": cubes, "a_lm": alms, "pointing buffers": buffers,
                                     "chunk streams": b["stream"] * nreg * m * slots,
                                     "interpolation scratch": _interp_scratch(settings, m // d),
                                     "binning scratch": scratch, "running maps": 3 * state})
    return stages


class _GridStandIn(Pattern):
    """A pattern's extent, grid nodes and polarization only: what the quadrature count needs."""

    def __init__(self, name: str, theta_max: float, breaks: NDArray[np.float64], polarized: bool) -> None:
        self.name, self.theta_max, self.theta_breaks, self.polarized = name, float(theta_max), breaks, polarized
        self.source = f"reference {name}"

    def _power(self, theta: NDArray[np.float64], phi: NDArray[np.float64]) -> NDArray[np.float64]:
        raise NotImplementedError("a stand-in for the memory estimate only")  # pragma: no cover


def _reference_stand_ins(names: Sequence[str]) -> list[Pattern]:
    """The reference files' grids (beams.reference_files) without writing them: main's uv grid, the cuts."""
    def cuts(step_deg: float, top_deg: float) -> NDArray[np.float64]:
        return np.radians(np.arange(round(top_deg / step_deg) + 1) * step_deg)

    grids = {"main": (np.radians(REFERENCE_COVERAGE_DEG["main"]), np.zeros(0)),
             "intermediate": (np.radians(INTERMEDIATE_THETA_MAX_DEG),
                              cuts(INTERMEDIATE_DTHETA_DEG, INTERMEDIATE_THETA_MAX_DEG)),
             "far": (np.pi, cuts(FAR_DTHETA_DEG, 180.0))}
    return [_GridStandIn(n, *grids.get(n, grids["far"]), polarized=True) for n in names]


def run_regions(cfg: RunConfig) -> list[Region]:
    """The run's regions as the pipeline splits them, for the memory estimate (no integral computed).

    The reference pattern's regions are stand-ins with its files' grids (nothing is written);
    other patterns are built as the run builds them (a GRASP file is read).
    """
    beam = cfg.beam
    if beam.pattern == "reference" and not beam.region_files:
        patterns = _reference_stand_ins(beam.region_names)
    else:
        patterns = build_patterns(beam)
    return split_regions(patterns, edges=np.radians(beam.edges_deg), names=beam.region_names,
                         apodise=np.radians(beam.apodise_deg))


def run_memory(cfg: RunConfig, settings: Sequence[HarmonicSettings] | None = None, *,
               regions: Sequence[Region] | None = None, engine: str | None = None) -> MemoryEstimate:
    """Predicted peak memory of the run ``cfg`` describes, with the components alive at the peak.

    Parameters
    ----------
    cfg : RunConfig
        The run (``scan.preset`` picks the paper run or the mission).
    settings : sequence of HarmonicSettings, optional
        Per-region interpolator settings (default: the configuration's ``[engine]``).
    regions : sequence of Region, optional
        The run's regions (default: split from the configured patterns, :func:`run_regions`;
        only their extent and pattern grids are used).
    engine : {"harmonic", "direct"}, optional
        Overrides ``engine.kind`` (the direct engine has no interpolators).

    Returns
    -------
    MemoryEstimate
        Bytes above the interpreter's import baseline (module docstring for what is counted).
    """
    regions = run_regions(cfg) if regions is None else list(regions)
    engine = engine or cfg.engine.kind
    if engine == "harmonic" or cfg.scan.preset == "planck":
        settings = harmonic_settings(cfg) if settings is None else list(settings)
    else:
        settings = None
    drivers: dict[str, str] = {}
    if cfg.scan.preset == "planck":
        stages = _mission_stages(cfg, regions, settings, drivers)
    else:
        stages = _paper_stages(cfg, regions, settings, drivers)
    totals = {k: int(sum(v.values())) for k, v in stages.items()}
    peak = max(totals, key=totals.get)
    comps = stages[peak]
    return MemoryEstimate(total=totals[peak], stage=peak, components=dict(comps),
                          drivers={k: drivers.get(k, "") for k in comps}, stages=totals, parts=stages)


def run_memory_bytes(cfg: RunConfig, settings: Sequence[HarmonicSettings] | None = None, **kw) -> dict[str, int]:
    """:func:`run_memory` as a dict: the components alive at the peak, bytes, and their ``"total"``."""
    est = run_memory(cfg, settings, **kw)
    return {**est.components, "total": est.total}


def check_run_memory(cfg: RunConfig, settings: Sequence[HarmonicSettings] | None = None, *,
                     limit_bytes: int | None = None, regions: Sequence[Region] | None = None,
                     engine: str | None = None) -> MemoryEstimate:
    """The estimate of :func:`run_memory`, or :class:`RunMemoryError` if it exceeds :func:`memory_budget`.

    Raises
    ------
    RunMemoryError
        Naming the peak, the budget, the largest components with the keys that drive them, and
        what to change.
    """
    est = run_memory(cfg, settings, regions=regions, engine=engine)
    budget, how = memory_budget(limit_bytes)
    if est.total > budget:
        raise RunMemoryError(refusal(est, budget, how))
    return est


def refusal(est: MemoryEstimate, budget: int, how: str, *, see_plan: bool = True) -> str:
    """One line: why a run with estimate ``est`` does not fit in ``budget`` bytes (``how``: where it comes from)."""
    hint = _HINTS.get(est.largest, "cheaper settings")
    return (f"the run would need {format_bytes(est.total)} at its peak ({est.stage}) but may use "
            f"{format_bytes(budget)} ({how}): {est.describe()}; use {hint}"
            f"{'; gsc-harmonic plan prints the whole estimate' if see_plan else ''}")


def stage_table(est: MemoryEstimate) -> list[str]:
    """Lines: each stage's predicted total, and the peak stage's components with their drivers."""
    out = ["  stages: " + ", ".join(f"{k} {format_bytes(v)}" for k, v in est.stages.items())]
    for k in sorted(est.components, key=est.components.get, reverse=True):
        out.append(f"  {k:>22s} {format_bytes(est.components[k]):>10s}   {est.drivers.get(k, '')}")
    return out
