"""Cost and accuracy planner for the harmonic engine.

For each pattern region the planner predicts what one
``ducc0.totalconvolve.Interpolator`` costs and how accurate it is, and chooses
the cheapest per-region (lmax, kmax) that meets a target accuracy.

Modules
-------
:mod:`~gsc_harmonic.planner.cost`
    Memory (the data cube ducc0 will allocate) and time (a linear model,
    :class:`Rates`; :data:`DEFAULT_RATES`, :data:`MISSION_RATES`) of one interpolator.
:mod:`~gsc_harmonic.planner.calibration`
    :func:`measure_rates`: times real interpolators on the package's scans and fits :class:`Rates`.
:mod:`~gsc_harmonic.planner.memory`
    :func:`run_memory`: the predicted peak memory of a whole run, every array counted
    (pointing, streams, maps, pattern quadrature, sky, interpolators; measured constants,
    validate/measure_run_memory.py), :func:`check_run_memory` (the ``gsc-harmonic run``
    refusal, :class:`RunMemoryError`) and :func:`available_memory_bytes` of this machine.
:mod:`~gsc_harmonic.planner.accuracy`
    :class:`AccuracyModel`: the truncation error at (lmax, kmax) from the sky's and the
    regions' spectra (rms, rigorous bound, proxy-map estimate), :data:`SAFETY`, :data:`PRECISION_FLOOR`.
:mod:`~gsc_harmonic.planner.choice`
    :func:`choose_region` and :func:`plan` (:class:`Plan`, :class:`RegionPlan`, :class:`PlanError`).
:mod:`~gsc_harmonic.planner.report`
    :func:`format_plan`, :func:`check_fits` and :func:`plan_command` (``gsc-harmonic plan``, with
    the run's whole memory, :class:`RunMemoryReport`, against the budget ``run`` checks).
"""
from __future__ import annotations

from .accuracy import PRECISION_FLOOR, SAFETY, AccuracyModel
from .calibration import CALIBRATION_SIZES, calibration_pointing, measure_rates
from .choice import Plan, PlanError, RegionPlan, choose_region, plan
from .cost import DEFAULT_RATES, MISSION_RATES, Rates, cube_shape, predict_memory, predict_times
from .memory import (GIB, HEADROOM, MIB, MemoryEstimate, RunMemoryError, available_memory_bytes, check_run_memory,
                     format_bytes, memory_budget, run_memory, run_memory_bytes)
from .report import RunMemoryReport, check_fits, format_plan, plan_command

__all__ = ["Rates", "DEFAULT_RATES", "MISSION_RATES", "SAFETY", "PRECISION_FLOOR", "PlanError", "RegionPlan", "Plan",
           "AccuracyModel", "CALIBRATION_SIZES", "GIB", "MIB",
           "cube_shape", "predict_memory", "predict_times", "measure_rates", "calibration_pointing",
           "available_memory_bytes", "choose_region", "plan", "format_plan", "check_fits", "plan_command",
           "HEADROOM", "MemoryEstimate", "RunMemoryError", "RunMemoryReport", "check_run_memory", "format_bytes",
           "memory_budget", "run_memory", "run_memory_bytes"]
