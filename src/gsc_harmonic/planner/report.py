"""Report of a plan: the printed tables, the fit check and the ``gsc-harmonic plan`` command.

The run's whole memory (every array, :func:`~gsc_harmonic.planner.memory.run_memory`) is the
estimate ``gsc-harmonic run`` checks before it starts: the plan prints it for the chosen and the
configured settings against the same budget (:func:`~gsc_harmonic.planner.memory.memory_budget`),
so that what the plan says of the configured settings is what ``run`` does.
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

from ..config import RunConfig
from .accuracy import SAFETY
from .choice import Plan, PlanError, RegionPlan, plan
from .memory import (
    GIB,
    MIB,
    MemoryEstimate,
    format_bytes,
    memory_budget,
    refusal,
    run_memory,
    run_regions,
    stage_table,
)

__all__ = ["RunMemoryReport", "check_fits", "format_plan", "format_run_memory", "plan_command"]


@dataclass(frozen=True)
class RunMemoryReport:
    """The run's predicted peak memory with the plan's chosen and the configuration's own settings.

    Parameters
    ----------
    chosen, configured : MemoryEstimate or None
        :func:`~gsc_harmonic.planner.memory.run_memory` with the plan's settings (None when no
        plan was made) and with the configuration's ``[engine]``.
    budget : int
        Bytes the run may use (:func:`~gsc_harmonic.planner.memory.memory_budget`).
    budget_text : str
        Where the budget comes from.
    """

    chosen: MemoryEstimate | None
    configured: MemoryEstimate
    budget: int
    budget_text: str

    @property
    def configured_fits(self) -> bool:
        """Whether ``gsc-harmonic run`` accepts the configured settings (the same test as its check)."""
        return self.configured.total <= self.budget


def _table(rows: Sequence[RegionPlan]) -> list[str]:
    """Lines of a table of ``rows`` (GiB, MiB, s; errors relative to each peak, peak in K) and their total."""
    head = (f"{'region':>14s} {'lmax':>5s} {'kmax':>5s} {'eps':>7s} {'prec':>7s} {'cube GiB':>9s} {'alm MiB':>8s} "
            f"{'setup s':>8s} {'interp s':>9s} {'pred err':>9s} {'rms':>8s} {'bound':>8s} {'peak K':>9s}")
    out = [head]
    for r in rows:
        out.append(f"{r.region:>14s} {r.lmax:5d} {r.kmax:5d} {r.epsilon:7.0e} {r.precision:>7s} "
                   f"{r.cube_bytes / GIB:9.3f} {r.alm_bytes / MIB:8.1f} {r.setup_s:8.2f} {r.interpol_s:9.2f} "
                   f"{r.predicted_error:9.2e} {r.rms:8.1e} {r.bound:8.1e} {r.peak_K:9.3e}")
    out.append(f"{'total':>14s} {'':>5s} {'':>5s} {'':>7s} {'':>7s} {sum(r.cube_bytes for r in rows) / GIB:9.3f} "
               f"{sum(r.alm_bytes for r in rows) / MIB:8.1f} {sum(r.setup_s for r in rows):8.2f} "
               f"{sum(r.interpol_s for r in rows):9.2f}")
    return out


def format_run_memory(mem: RunMemoryReport) -> list[str]:
    """Lines of the run-memory block: the peak with the chosen and the configured settings, and the parts."""
    head = (f"run memory (every array of the run, predicted peak above the interpreter; budget "
            f"{format_bytes(mem.budget)} = {mem.budget_text}):")
    lines = [head]
    shown = mem.chosen if mem.chosen is not None else mem.configured
    if mem.chosen is not None:
        lines.append(f"  chosen settings:     peak {format_bytes(mem.chosen.total)} ({mem.chosen.stage})")
    verdict = "'gsc-harmonic run' starts it" if mem.configured_fits else "'gsc-harmonic run' refuses it"
    lines.append(f"  configured settings: peak {format_bytes(mem.configured.total)} ({mem.configured.stage}); "
                 f"{verdict}")
    lines += stage_table(shown)
    return lines


def format_plan(plan: Plan, memory: RunMemoryReport | None = None) -> str:
    """The plan as a printed table: chosen settings, the configuration's own, totals and the verdict.

    Parameters
    ----------
    plan : Plan
        The plan.
    memory : RunMemoryReport, optional
        The run's whole memory (:func:`plan_command` gives it); printed before the verdict.

    Returns
    -------
    str
        Lines of text (memory in GiB / MiB, times in s, errors relative to each region's peak in K).
    """
    total, limit = format_bytes(plan.total_memory_bytes), format_bytes(plan.memory_limit_bytes)
    if memory is None:
        lim = "available on this machine" if plan.memory_limit_is_machine else "limit"
        mem_line = f"memory: chosen {total}, {lim} {limit}"
    else:
        mem_line = f"interpolators: chosen {total} of the {limit} the run's other arrays leave them"
    head = (f"harmonic-engine plan: {plan.n_samples} samples, target max error <= {plan.target:.1e} of each "
            f"region's peak |G_r| (accuracy model at lmax_ref={plan.lmax_ref}, kmax_ref={plan.kmax_ref})")
    model = (f"time model: {plan.rates.machine} ({plan.rates.date}), {plan.rates.nthreads} threads, "
             f"{plan.rates.ordering}-ordered pointings; errors relative to the peak; 'pred err' = {SAFETY} x "
             f"proxy-map estimate + max(epsilon, precision floor), 'rms' orientation average, 'bound' rigorous")
    lines = [head, "", "chosen (cheapest settings meeting the target):"]
    lines += _table(plan.rows)
    lines += ["", "configured (engine.lmax / engine.kmax):"]
    lines += _table(plan.configured)
    lines += ["", mem_line, model]
    if memory is not None:
        lines += format_run_memory(memory)
    lines += [f"use: {' '.join('--set ' + o for o in plan.overrides())}",
              ("fits: yes; " if plan.fits else "fits: NO; ") + plan.reason]
    return "\n".join(lines)


def check_fits(plan: Plan) -> None:
    """Raise :class:`~.choice.PlanError` with the plan's reason (naming the region) unless it fits.

    Parameters
    ----------
    plan : Plan
        The plan.

    Raises
    ------
    PlanError
        If ``plan.fits`` is False.
    """
    if not plan.fits:
        raise PlanError(plan.reason)


def plan_command(cfg: RunConfig, *, target: float = 1e-3, memory_limit_bytes: int | None = None) -> int:
    """``gsc-harmonic plan CONFIG``: print the plan and the run's memory; 0 if it fits, 1 if not (with the reason).

    The whole run (every array, :func:`~gsc_harmonic.planner.memory.run_memory`) must fit in
    the budget: when its arrays other than the interpolators already exceed it, no (lmax, kmax)
    can help and the command says so at once (no accuracy model is built); otherwise the plan's
    interpolators get what those arrays leave, and the chosen settings' whole run is checked.

    Parameters
    ----------
    cfg : RunConfig
        The run.
    target : float
        Required maximum error relative to each region's peak |G_r|.
    memory_limit_bytes : int, optional
        Memory the whole run may use, bytes (default: 90 % of the available memory, as
        ``gsc-harmonic run`` checks).

    Returns
    -------
    int
        The exit status.
    """
    budget, how = memory_budget(memory_limit_bytes)
    regions = run_regions(cfg)
    configured = run_memory(cfg, regions=regions, engine="harmonic")
    floor, beside = configured.without_interpolators()
    if floor > budget:  # pointing, streams, maps...: no choice of lmax / kmax brings the run under the budget
        mem = RunMemoryReport(None, configured, budget, how)
        head = (f"gsc-harmonic plan: the run cannot fit, whatever engine.lmax / engine.kmax: "
                f"{format_bytes(floor)} without its interpolators")
        verdict = "fits: NO; " + refusal(configured, budget, how, see_plan=False)
        print("\n".join([head, *format_run_memory(mem), verdict]))
        return 1
    p = plan(cfg, target=target, memory_limit_bytes=max(budget - beside, 0))
    chosen = run_memory(cfg, p.settings(), regions=regions, engine="harmonic")
    if p.fits and chosen.total > budget:
        p = replace(p, fits=False, reason=refusal(chosen, budget, how, see_plan=False))
    print(format_plan(p, RunMemoryReport(chosen, configured, budget, how)))
    return 0 if p.fits else 1
