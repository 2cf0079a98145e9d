"""Choice of per-region settings: the cheapest (lmax, kmax) meeting a target, and the whole :class:`Plan`.

:func:`plan` builds the accuracy model (:mod:`~gsc_harmonic.planner.accuracy`)
for a configuration, with the peaks |G_r| of a cheap pilot run of the harmonic
engine on (a subset of) the configured scan, then chooses each region's
settings with :func:`choose_region` under the cost model
(:mod:`~gsc_harmonic.planner.cost`) and checks the memory they need together.
"""
from __future__ import annotations

import logging
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..beams.expand import region_beam_alm
from ..beams.regions import Region, region_integral
from ..config import RunConfig
from ..conventions import frames_to_euler
from ..convolve.harmonic import HarmonicEngine, HarmonicSettings
from ..pipeline.mission import mission_npoints, pilot_pointing
from ..pipeline.paper_run import build_regions, build_sky, harmonic_settings
from ..scan.from_config import scan_from_config
from ..sky.base import Sky
from .accuracy import PRECISION_FLOOR, SAFETY, AccuracyModel
from .cost import (
    DEFAULT_RATES,
    MISSION_RATES,
    Rates,
    _threads,
    cube_shape,
    predict_memory,
    predict_times,
)
from .memory import _size, available_memory_bytes

__all__ = ["Plan", "PlanError", "RegionPlan", "choose_region", "plan"]

# the package's name, not this module's: log records keep the name they had before the split
log = logging.getLogger(__package__)


class PlanError(RuntimeError):
    """A plan that cannot run: an interpolator does not fit in memory, or no setting meets the target."""


@dataclass(frozen=True)
class RegionPlan:
    """Predicted cost and accuracy of one region's interpolator.

    Errors are relative to the region's peak |G_r| (``peak_K``) on the scan;
    ``predicted_error`` = :data:`~.accuracy.SAFETY` x truncation ``estimate`` + interpolation term
    ``max(epsilon, precision floor)``; ``rms`` and ``bound`` as in :mod:`~gsc_harmonic.planner.accuracy`.

    Parameters
    ----------
    region : str
        Region name.
    lmax, kmax, epsilon, precision, nthreads
        The interpolator's settings (:class:`~gsc_harmonic.convolve.harmonic.HarmonicSettings`).
    cube : tuple of int
        (Npsi, Ntheta, Nphi) of its data cube.
    cube_bytes, alm_bytes : int
        Memory of the cube and of the a_lm / b_lk arrays, bytes.
    setup_s, interpol_s : float
        Predicted set-up time and interpolation time of the planned samples, s.
    predicted_error, estimate, rms, bound : float
        Errors relative to ``peak_K`` (dimensionless).
    peak_K : float
        The region's peak |G_r| on the scan, K.
    """

    region: str
    lmax: int
    kmax: int
    epsilon: float
    precision: str
    nthreads: int
    cube: tuple[int, int, int]
    cube_bytes: int
    alm_bytes: int
    setup_s: float
    interpol_s: float
    predicted_error: float
    estimate: float
    rms: float
    bound: float
    peak_K: float

    @property
    def memory_bytes(self) -> int:
        """Cube and a_lm together, bytes."""
        return self.cube_bytes + self.alm_bytes

    def settings(self) -> HarmonicSettings:
        """These settings as the engine takes them."""
        return HarmonicSettings(lmax=self.lmax, kmax=self.kmax, epsilon=self.epsilon, precision=self.precision,
                                nthreads=self.nthreads)


@dataclass(frozen=True)
class Plan:
    """A per-region plan: ``rows`` are the chosen settings, ``configured`` the configuration's own.

    ``fits`` is False when a chosen row misses the target or the rows together need more
    memory than ``memory_limit_bytes`` (default: the machine's available memory); ``reason`` says why.

    Parameters
    ----------
    rows, configured : tuple of RegionPlan
        The chosen settings and the configuration's own, in region order.
    target : float
        Required maximum error relative to each region's peak |G_r|.
    n_samples : int
        Samples planned for (also the ``npoints`` hint).
    memory_limit_bytes : int
        Memory the interpolators may use together, bytes.
    memory_limit_is_machine : bool
        Whether that limit is the machine's available memory.
    fits : bool
        Whether the plan can run.
    reason : str
        Why (or why not), naming the region at fault.
    lmax_ref, kmax_ref : int
        Expansion the accuracy model was computed at.
    rates : Rates
        The cost model used.
    timings : dict
        Seconds spent per planning step.
    model : AccuracyModel or None
        The accuracy model (reusable by a later :func:`plan` of the same regions and sky).
    """

    rows: tuple[RegionPlan, ...]
    configured: tuple[RegionPlan, ...]
    target: float
    n_samples: int
    memory_limit_bytes: int
    memory_limit_is_machine: bool
    fits: bool
    reason: str
    lmax_ref: int
    kmax_ref: int
    rates: Rates
    timings: dict = field(default_factory=dict)
    model: AccuracyModel | None = field(default=None, repr=False, compare=False)

    @property
    def total_memory_bytes(self) -> int:
        """All regions' interpolators together (the engine keeps every one alive)."""
        return int(sum(r.memory_bytes for r in self.rows))

    @property
    def total_setup_s(self) -> float:
        """Set-up time of all regions' interpolators, s."""
        return float(sum(r.setup_s for r in self.rows))

    @property
    def total_interpol_s(self) -> float:
        """Interpolation time of all regions, s."""
        return float(sum(r.interpol_s for r in self.rows))

    def settings(self) -> list[HarmonicSettings]:
        """The chosen per-region :class:`HarmonicSettings`, in region order."""
        return [r.settings() for r in self.rows]

    def overrides(self) -> list[str]:
        """``--set`` overrides that put the chosen settings into a configuration."""
        return [f"engine.lmax=[{','.join(str(r.lmax) for r in self.rows)}]",
                f"engine.kmax=[{','.join(str(r.kmax) for r in self.rows)}]"]


def _region_row(model: AccuracyModel, name: str, lmax: int, kmax: int, epsilon: float, precision: str,
                nthreads: int, npoints: int | None, n_samples: int, rates: Rates) -> RegionPlan:
    """Predicted cost and accuracy of region ``name`` at (lmax, kmax)."""
    shape = cube_shape(lmax, kmax, epsilon, precision, npoints, nthreads)
    cube_b, alm_b = predict_memory(lmax, kmax, epsilon, precision, npoints, nthreads)
    setup, interp = predict_times(lmax, kmax, epsilon, n_samples, precision, npoints, nthreads, rates)
    est = model.estimate(name, lmax, kmax)
    return RegionPlan(region=name, lmax=int(lmax), kmax=int(kmax), epsilon=float(epsilon), precision=precision,
                      nthreads=int(nthreads), cube=shape, cube_bytes=cube_b, alm_bytes=alm_b, setup_s=setup,
                      interpol_s=interp, predicted_error=SAFETY * est + max(epsilon, PRECISION_FLOOR[precision]),
                      estimate=est, rms=model.rms(name, lmax, kmax), bound=model.bound(name, lmax, kmax),
                      peak_K=model.peaks.get(name, 0.0))


def choose_region(model: AccuracyModel, name: str, target: float, *, epsilon: float, precision: str = "float64",
                  nthreads: int = 0, npoints: int | None = None, n_samples: int = 1, rates: Rates | None = None,
                  objective: str = "time", max_iter: int = 12) -> tuple[int, int] | None:
    """Cheapest (lmax, kmax) whose predicted error (SAFETY x estimate + interpolation term) is <= ``target``.

    For each lmax the smallest kmax with ``crest x rms <= budget`` is taken and the cheapest
    (``objective`` = "time": set-up + interpolation; "memory": cube bytes) is checked with the
    proxy-map estimate; the crest factor starts at 1 (max >= rms always) and is raised to the
    checked candidate's own crest until the check passes.  From the candidate that passes, a
    strictly cheaper neighbour one step down, (lmax - 1, kmax) or (lmax, kmax - 1), is taken
    while its estimate still meets the budget (:func:`_descend`): one step cheaper than the
    answer is predicted to miss the target.

    Parameters
    ----------
    model : AccuracyModel
        Accuracy model holding region ``name``.
    name : str
        Region.
    target : float
        Required maximum error relative to the region's peak |G_r|.
    epsilon, precision, nthreads, npoints
        Interpolator settings and ``npoints`` hint (:func:`~.cost.cube_shape`).
    n_samples : int
        Samples to interpolate (for the time objective).
    rates : Rates, optional
        Cost model (default :data:`~.cost.DEFAULT_RATES`).
    objective : {"time", "memory"}
        What "cheapest" minimises: set-up + interpolation time (s), or cube bytes.
    max_iter : int
        Rounds of raising the crest factor.

    Returns
    -------
    tuple of int or None
        (lmax, kmax), or None if nothing up to (lmax_ref, kmax_ref) meets the target.
    """
    rates = DEFAULT_RATES if rates is None else rates
    budget = (target - max(epsilon, PRECISION_FLOOR[precision])) / SAFETY
    if budget <= 0:
        return None
    rms = model.rms_table(name)
    L_all = np.arange(1, model.lmax_ref + 1)
    cost_cache: dict[tuple[int, int], float] = {}

    def cost(L: int, K: int) -> float:
        key = (L, K)
        if key not in cost_cache:
            if objective == "memory":
                cost_cache[key] = float(predict_memory(L, K, epsilon, precision, npoints, nthreads)[0])
            else:
                cost_cache[key] = float(sum(predict_times(L, K, epsilon, n_samples, precision, npoints, nthreads,
                                                          rates)))
        return cost_cache[key]

    crest = 1.0
    for _ in range(max_iter):
        best = None
        for L in L_all:
            kcap = min(int(L), model.kmax_ref)
            ok = np.nonzero(crest * rms[L, :kcap + 1] <= budget)[0]
            if ok.size == 0:
                continue
            K = int(ok[0])
            c = cost(int(L), K)
            if best is None or c < best[0]:
                best = (c, int(L), K)
        if best is None:
            return None
        _, L, K = best
        est = model.estimate(name, L, K)
        if est <= budget:
            return _descend(model, name, L, K, budget, cost)
        r = rms[L, K]
        crest = max(crest * 1.25, 1.05 * est / r if r > 0 else crest * 2.0)
    return None


def _descend(model: AccuracyModel, name: str, lmax: int, kmax: int, budget: float,
             cost: Callable[[int, int], float], max_rounds: int = 4) -> tuple[int, int]:
    """From (lmax, kmax) meeting ``budget``, the cheapest setting below it along lmax, then kmax, that still does.

    The crest-factor search only checks the cheapest candidate of each round, so a cheaper
    setting whose estimate also meets the budget can remain.  Along each axis (the other held)
    the smallest value meeting the budget is found by bisection (the estimate falls as more is
    kept), then the cheapest value between it and the current one is taken (the cost model is
    not monotonic: FFT sizes), the larger on a tie; rounds repeat until neither axis moves.  From
    the result neither one-step-cheaper neighbour, (lmax - 1, kmax) or (lmax, kmax - 1), meets
    the budget at a lower cost.
    """
    L, K = int(lmax), int(kmax)
    rms = model.rms_table(name)
    known: dict[tuple[int, int], bool] = {}

    def meets(lm: int, km: int) -> bool:
        if (lm, km) not in known:  # max >= rms: the precomputed rms rules most candidates out for free
            known[(lm, km)] = bool(rms[lm, km] <= budget) and model.estimate(name, lm, km) <= budget
        return known[(lm, km)]

    def lowest(lo: int, hi: int, ok: Callable[[int], bool]) -> int:
        """The smallest v in [lo, hi] with ok(v), ok(hi) holding (bisection)."""
        while lo < hi:
            mid = (lo + hi) // 2
            if ok(mid):
                hi = mid
            else:
                lo = mid + 1
        return hi

    for _ in range(max_rounds):
        before = (L, K)
        l_min = lowest(max(1, K), L, lambda v, k=K: meets(v, k))
        L = min(range(l_min, L + 1), key=lambda v, k=K: (cost(v, k), -v))
        k_min = lowest(0, K, lambda v, lm=L: meets(lm, v))
        K = min(range(k_min, K + 1), key=lambda v, lm=L: (cost(lm, v), -v))
        if (L, K) == before:
            break
    return L, K


def _pilot_peaks(sky: Sky, regions: Sequence[Region], ptg: NDArray[np.float64], norm: float, lmax: int,
                 nthreads: int) -> dict[str, float]:
    """Peak |G_r| (K) at pointings ``ptg`` (n, 3) from a cheap harmonic run (lmax <= 256, kmax <= 8, eps 1e-4)."""
    lp = min(int(lmax), 256)
    st = HarmonicSettings(lmax=lp, kmax=min(8, lp), epsilon=1e-4, nthreads=nthreads)
    eng = HarmonicEngine(sky, regions, st, norm=norm, npoints=int(ptg.shape[0]))
    out = eng.convolve_pointing(ptg)
    return {k: float(np.max(np.abs(v))) for k, v in out.items()}


def _scan_samples(cfg: RunConfig, pilot_samples: int) -> tuple[int, Callable[[], NDArray[np.float64]]]:
    """Pointings the interpolators will see over the run, and a maker of the pilot run's pointings.

    Parameters
    ----------
    cfg : RunConfig
        The run; ``scan.preset`` picks the scan.
    pilot_samples : int
        About how many pilot pointings: whole rings of the paper scan, or (planck preset) whole
        circles of evenly spread pointing periods, every detector.

    Returns
    -------
    total : int
        Samples of the paper scan (times its detectors), or every pointing of the mission (all detectors, one circle per
        period with ring sets: :func:`~gsc_harmonic.pipeline.mission.mission_npoints`).
    pilot : callable
        ``pilot()`` gives the pilot pointings (theta, phi, psi), radians, galactic, shape (..., 3).
    """
    scan = scan_from_config(cfg.scan)
    if cfg.scan.preset == "planck":  # the mission: every pointing the interpolators will see
        # resampled circles: their phase count follows the configured regions' largest lmax
        total = mission_npoints(scan, cfg.mission.ring_set_reuse, lmax=max(s.lmax for s in harmonic_settings(cfg)))

        def pilot() -> NDArray[np.float64]:
            return pilot_pointing(scan, pilot_samples)
    else:
        total = scan.n_total * len(cfg.scan.detectors())  # every detector's pointing (one beam centre)

        def pilot() -> NDArray[np.float64]:
            step = max(1, round(scan.n_spin * scan.n_samples / max(pilot_samples, 1)))
            return frames_to_euler(scan.beam_frames(slice(None, None, step), coord="G"))
    return total, pilot


def _accuracy_model(regions: Sequence[Region], sky: Sky, pilot: Callable[[], NDArray[np.float64]],
                    lmax_ref: int | None, kmax_ref: int, nthreads: int, peaks: Mapping[str, float] | None,
                    timings: dict[str, float]) -> AccuracyModel:
    """The regions' b_lk at (lmax_ref, kmax_ref), the pilot's peaks (unless given) and the model of both.

    ``lmax_ref`` None is the sky's band limit; ``kmax_ref`` is capped at ``lmax_ref``.  Adds
    ``beam_alm_s`` and ``pilot_s`` (s) to ``timings``.
    """
    t0 = time.perf_counter()
    lmax_ref = sky.lmax_native if lmax_ref is None else int(lmax_ref)
    kmax_ref = min(int(kmax_ref), lmax_ref)
    beam_alm = {}
    for r in regions:
        beam_alm[r.name], _ = region_beam_alm(r, lmax_ref, kmax_ref, nthreads=_threads(nthreads))
    norm = float(sum(region_integral(r) for r in regions))
    timings["beam_alm_s"] = time.perf_counter() - t0
    t0 = time.perf_counter()
    if peaks is None:
        peaks = _pilot_peaks(sky, regions, pilot().reshape(-1, 3), norm, lmax_ref, nthreads)
    timings["pilot_s"] = time.perf_counter() - t0
    return AccuracyModel(sky.alm(lmax_ref), beam_alm, norm, peaks, lmax_ref, kmax_ref)


def _unreachable(model: AccuracyModel, name: str, target: float, epsilon: float, precision: str,
                 row_args: tuple) -> tuple[RegionPlan, str]:
    """The best row (at lmax_ref, kmax_ref) of a region no setting brings to ``target``, and why."""
    lmax_ref, kmax_ref = model.lmax_ref, model.kmax_ref
    best = _region_row(model, name, lmax_ref, kmax_ref, *row_args)
    floor = max(epsilon, PRECISION_FLOOR[precision])
    if floor >= target and precision == "float32" and epsilon < PRECISION_FLOOR[precision]:
        hint = "use precision float64 or raise the target"
    elif floor >= target:
        hint = "lower epsilon or raise the target"
    else:
        hint = "raise kmax_ref (or the sky's band limit) or the target"
    problem = (f"region {name}: no lmax <= {lmax_ref}, kmax <= {kmax_ref} meets {target:.1e} of peak "
               f"|G_{name}| = {model.peaks.get(name, 0.0):.3e} K (best predicted {best.predicted_error:.2e} at "
               f"lmax={lmax_ref}, kmax={kmax_ref}, epsilon={epsilon:.0e} {precision}); {hint}")
    return best, problem


def _choose_rows(model: AccuracyModel, names: Sequence[str], target: float, limit: int, common: dict,
                 row_args: tuple) -> tuple[list[RegionPlan], list[str]]:
    """Each region's cheapest row meeting ``target`` (in time; in memory if the time-cheapest exceed ``limit``).

    Returns the rows and the problems (one per region no setting brings to the target).
    """
    epsilon, precision = common["epsilon"], common["precision"]
    problems: list[str] = []
    rows = []
    for name in names:
        choice = choose_region(model, name, target, **common)
        if choice is None:
            best, problem = _unreachable(model, name, target, epsilon, precision, row_args)
            problems.append(problem)
            rows.append(best)
            continue
        rows.append(_region_row(model, name, *choice, *row_args))
    if not problems and sum(x.memory_bytes for x in rows) > limit:
        # trade time for memory: the smallest cubes that still meet the target
        alt = []
        for name, row in zip(names, rows):
            choice = choose_region(model, name, target, **common, objective="memory")
            alt.append(_region_row(model, name, *choice, *row_args) if choice else row)
        if sum(x.memory_bytes for x in alt) < sum(x.memory_bytes for x in rows):
            rows = alt
    return rows, problems


def _memory_problem(rows: Sequence[RegionPlan], limit: int, limit_is_machine: bool, precision: str) -> str | None:
    """Why ``rows`` do not fit in ``limit`` bytes (naming the largest region), or None if they fit."""
    total = sum(x.memory_bytes for x in rows)
    if total <= limit:
        return None
    where = f"the machine has {_size(limit)} available" if limit_is_machine else f"the limit is {_size(limit)}"
    big = max(rows, key=lambda x: x.memory_bytes)
    hint = "lower kmax or use precision float32" if precision == "float64" else "lower kmax or lmax"
    if big.memory_bytes > limit:
        return (f"region {big.region}: lmax={big.lmax}, kmax={big.kmax} needs "
                f"{_size(big.cube_bytes)} of interpolator cube (+{_size(big.alm_bytes)} a_lm), {where}; {hint}")
    return (f"regions {', '.join(x.region for x in rows)} together need {_size(total)} of "
            f"interpolator cubes (the engine keeps all alive; largest: region {big.region}, "
            f"lmax={big.lmax}, kmax={big.kmax}, {_size(big.memory_bytes)}), {where}; {hint}")


def plan(cfg: RunConfig, n_samples: int | None = None, target: float = 1e-3,
         memory_limit_bytes: int | None = None, *, epsilon: float | None = None, precision: str | None = None,
         nthreads: int | None = None, rates: Rates | None = None, lmax_ref: int | None = None,
         kmax_ref: int = 256, pilot_samples: int = 20_000, regions: Sequence[Region] | None = None,
         sky: Sky | None = None, peaks: Mapping[str, float] | None = None,
         model: AccuracyModel | None = None) -> Plan:
    """Plan the harmonic engine for a configuration.

    Parameters
    ----------
    cfg : RunConfig
        The run (pattern, regions, sky, scan; ``engine`` gives epsilon, precision, nthreads and
        the configured lmax/kmax, planned alongside the chosen ones).
    n_samples : int, optional
        Samples to interpolate (default: the scan's ``n_spin x n_samples``; for ``scan.preset =
        "planck"`` the mission's pointings, :func:`~gsc_harmonic.pipeline.mission.mission_npoints`); also
        the ``npoints`` hint, as :func:`~gsc_harmonic.pipeline.paper_run.compute_signals` passes it.
    target : float
        Required maximum error of each region relative to its peak |G_r| on the scan, in (0, 1).
    memory_limit_bytes : int, optional
        Memory the interpolators may use together, bytes (default: available memory of this machine).
    epsilon, precision, nthreads : optional
        Override ``cfg.engine``.
    rates : Rates, optional
        Cost model (default :data:`~.cost.MISSION_RATES` for ``scan.preset = "planck"``, else
        :data:`~.cost.DEFAULT_RATES`).
    lmax_ref, kmax_ref : int
        Generous expansion the accuracy model is computed at (default: the sky's band limit and
        min(lmax_ref, 256)).
    pilot_samples : int
        About how many samples of the scan (whole rings; for a mission whole circles of evenly
        spread pointing periods, every detector) the pilot run for the peaks uses.
    regions, sky, peaks : optional
        Pre-built regions and sky (default: from ``cfg``) and peak |G_r| in K (default: the pilot run).
    model : AccuracyModel, optional
        A previous plan's ``model`` for the same regions and sky (skips the b_lk and the pilot run;
        ``lmax_ref``, ``kmax_ref`` and ``peaks`` are then the model's).

    Returns
    -------
    Plan
        Chosen and configured rows, whether they fit and why; never raises for a plan that does
        not fit (:func:`~gsc_harmonic.planner.report.check_fits` does).

    Raises
    ------
    ValueError
        For a target outside (0, 1), ``n_samples < 1`` or a ``model`` lacking a region.
    """
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    e = cfg.engine
    epsilon = e.epsilon if epsilon is None else float(epsilon)
    precision = e.precision if precision is None else precision
    nthreads = e.nthreads if nthreads is None else int(nthreads)
    if rates is None:  # a mission's time line is far more cache-friendly than the paper's rings
        rates = MISSION_RATES if cfg.scan.preset == "planck" else DEFAULT_RATES
    if not (0.0 < target < 1.0):
        raise ValueError(f"plan: target = {target!r} must be in (0, 1) (a fraction of each region's peak |G_r|)")
    total, pilot = _scan_samples(cfg, pilot_samples)
    n_samples = total if n_samples is None else int(n_samples)
    if n_samples < 1:
        raise ValueError(f"plan: n_samples = {n_samples!r} must be >= 1")
    regions = build_regions(cfg.beam) if regions is None else list(regions)
    sky = build_sky(cfg.sky) if sky is None else sky
    timings["inputs_s"] = time.perf_counter() - t0

    if model is None:
        model = _accuracy_model(regions, sky, pilot, lmax_ref, kmax_ref, nthreads, peaks, timings)
    else:
        missing = [r.name for r in regions if r.name not in model.names]
        if missing:
            raise ValueError(f"plan: the given model has no regions {missing}")
    lmax_ref, kmax_ref = model.lmax_ref, model.kmax_ref

    t0 = time.perf_counter()
    limit_is_machine = memory_limit_bytes is None
    limit = available_memory_bytes() if memory_limit_bytes is None else int(memory_limit_bytes)
    common = {"epsilon": epsilon, "precision": precision, "nthreads": nthreads, "npoints": n_samples, "n_samples": n_samples,
                  "rates": rates}
    row_args = (epsilon, precision, nthreads, n_samples, n_samples, rates)
    configured = tuple(_region_row(model, r.name, eng.lmax, eng.kmax, *row_args)
                       for r, eng in zip(regions, cfg.region_engines()))
    names = [r.name for r, _ in zip(regions, configured)]
    rows, problems = _choose_rows(model, names, target, limit, common, row_args)
    if not problems:
        memory = _memory_problem(rows, limit, limit_is_machine, precision)
        if memory is not None:
            problems.append(memory)
    if kmax_ref < lmax_ref:
        at_cap = [x.region for x in rows if x.kmax >= kmax_ref]
        if at_cap:
            log.warning("plan: regions %s chose kmax = kmax_ref = %d; beam power beyond it is not modelled",
                        at_cap, kmax_ref)
    timings["choose_s"] = time.perf_counter() - t0
    reason = "; ".join(problems) if problems else (
        f"every region meets {target:.1e} of its peak and the interpolators need "
        f"{_size(sum(x.memory_bytes for x in rows))} of {_size(limit)}")
    return Plan(rows=tuple(rows), configured=configured, target=float(target), n_samples=n_samples,
                memory_limit_bytes=int(limit), memory_limit_is_machine=limit_is_machine, fits=not problems,
                reason=reason, lmax_ref=lmax_ref, kmax_ref=kmax_ref, rates=rates, timings=timings, model=model)
