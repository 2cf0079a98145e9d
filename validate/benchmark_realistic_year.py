"""Benchmark: a detector-year on a realistic-resolution Galaxy, ring sets off, maps only.

The synthetic Galaxy at ``sky.nside = 1024`` smoothed to ``sky.fwhm_arcmin = 10`` (band limit 3071;
``gsc_harmonic.sky.galaxy``, "Resolution"), the planck preset with one detector (the paper's 30 GHz
horn, theta_B = 5.62 deg, phi_B = 126.03 deg, psi_pol = 0), ``mission.ring_set_reuse = false``,
``mission.write_tod = false``.  Numbers are measured and saved as JSON; nothing is asserted.

    python validate/benchmark_realistic_year.py                  # the whole year (the lead's quiet machine)
    python validate/benchmark_realistic_year.py --days 3 --label "shared machine, provisional"
    python validate/benchmark_realistic_year.py --days 30 --reuse-plan OUT.json   # skip re-planning (~5 min)

Steps:

1. the planner (:func:`gsc_harmonic.planner.plan`) chooses each region's (lmax, kmax) for
   ``--target`` (1e-3 of each region's peak) on the year's pointings, with the accuracy model at
   ``--lmax-ref`` (default 1535: a 33' Gaussian beam's b_l is 3e-9 there, and the proxy maps at
   nside 2048 keep the plan to minutes; the sky's own 3071 would make them nside 4096).  Its
   predicted interpolator memory, set-up and interpolation time and error are printed, with the
   whole run's predicted peak (:func:`gsc_harmonic.planner.run_memory`), for the year and for the
   run as measured;
2. ``gsc-harmonic run`` in a subprocess under ``/usr/bin/time -v`` (else ``resource``'s children
   peak): wall time, peak resident set and the run's own stage timings (``summary.json``);
3. with ``--days`` shorter than a year the year is EXTRAPOLATED (labelled so): pattern and sky
   time and set-up once, the streaming time scaled by the number of samples.  The short run's
   interpolators get the short run's ``npoints`` (a smaller cube than the year's); the planner's
   set-up for both is printed beside it.  Peak memory does not grow with length (docs/mission.md,
   Performance) except the year's larger cube, which the planner's year prediction includes.

Targets of the year (docs/mission.md, Performance): <= 10 min wall, <= 8 GiB.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

YEAR_DAYS = 365.25
TARGET_WALL_S, TARGET_GIB = 600.0, 8.0
DETECTOR = ["scan.detector_names=['lfi30_a']", "scan.detector_theta_b_deg=[5.62]",
            "scan.detector_phi_b_deg=[126.03]", "scan.detector_psi_pol_deg=[0.0]"]


def make_config(days: float, nside: int, fwhm_arcmin: float, output_nside: int | None, settings: dict | None = None):
    """The run's RunConfig (planck preset, one detector, reuse off, maps only, the fine Galaxy)."""
    from gsc_harmonic.config import RunConfig, apply_overrides

    items = ["scan.preset=planck", f"scan.mission_days={days!r}", "mission.ring_set_reuse=false",
             "mission.write_tod=false", "output.figures=false", 'sky.source="galaxy30"', f"sky.nside={nside}",
             f"sky.fwhm_arcmin={float(fwhm_arcmin)!r}", *DETECTOR]
    if output_nside is not None:
        items.append(f"output.nside={output_nside}")
    if settings:
        items += [f"engine.lmax={list(settings['lmax'])}", f"engine.kmax={list(settings['kmax'])}"]
    return apply_overrides(RunConfig(), items)


def run_predictions(cfg, settings: dict, n_samples: int) -> dict:
    """The planner's interpolator costs at ``n_samples`` (also the npoints hint) and the run's predicted peak.

    ``settings``: ``{"lmax": [...], "kmax": [...]}`` per region, in the configuration's region order.
    """
    from gsc_harmonic.convolve.harmonic import HarmonicSettings
    from gsc_harmonic.planner import run_memory
    from gsc_harmonic.planner.cost import MISSION_RATES, predict_memory, predict_times

    e = cfg.engine
    per = []
    for name, lmax, kmax in zip(cfg.region_names, settings["lmax"], settings["kmax"]):
        cube, alm = predict_memory(lmax, kmax, e.epsilon, e.precision, n_samples, e.nthreads)
        setup, interp = predict_times(lmax, kmax, e.epsilon, n_samples, e.precision, n_samples, e.nthreads,
                                      MISSION_RATES)
        per.append({"region": name, "cube_bytes": cube, "alm_bytes": alm, "setup_s": setup, "interpol_s": interp})
    mem = run_memory(cfg, [HarmonicSettings(lmax=lmax, kmax=kmax, epsilon=e.epsilon, precision=e.precision,
                                            nthreads=e.nthreads) for lmax, kmax in zip(settings["lmax"],
                                                                                       settings["kmax"])])
    return {"n_samples": n_samples, "regions": per, "setup_s": sum(x["setup_s"] for x in per),
            "interpol_s": sum(x["interpol_s"] for x in per), "peak_bytes": mem.total, "peak_gib": mem.total / 2**30,
            "peak_stage": mem.stage, "peak_components_bytes": dict(mem.components), "stages_bytes": dict(mem.stages)}


def plan_year(args) -> dict:
    """The planner's per-region choice for the year (its table printed), the sky built once for it."""
    from gsc_harmonic.pipeline.paper_run import build_sky
    from gsc_harmonic.planner import format_plan, plan

    cfg = make_config(YEAR_DAYS, args.nside, args.fwhm_arcmin, args.output_nside)
    t0 = time.perf_counter()
    sky = build_sky(cfg.sky)
    sky_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    p = plan(cfg, target=args.target, lmax_ref=args.lmax_ref, kmax_ref=args.kmax_ref, sky=sky)
    plan_s = time.perf_counter() - t0
    print(format_plan(p), flush=True)
    rows = [{"region": r.region, "lmax": r.lmax, "kmax": r.kmax, "predicted_error": r.predicted_error,
             "estimate": r.estimate, "rms": r.rms, "bound": r.bound, "peak_K": r.peak_K, "cube": list(r.cube),
             "cube_bytes": r.cube_bytes, "alm_bytes": r.alm_bytes, "setup_s": r.setup_s, "interpol_s": r.interpol_s}
            for r in p.rows]
    out = {"target": args.target, "lmax_ref": p.lmax_ref, "kmax_ref": p.kmax_ref, "fits": p.fits, "reason": p.reason,
           "sky_build_s_in_parent": sky_s, "plan_s": plan_s, "plan_timings_s": dict(p.timings),
           "n_samples_year": p.n_samples, "overrides": p.overrides(), "regions": rows,
           "rates": {"machine": p.rates.machine, "date": p.rates.date, "nthreads": p.rates.nthreads}}
    out["lmax"], out["kmax"] = [r.lmax for r in p.rows], [r.kmax for r in p.rows]
    return out


def _time_v(text: str) -> dict:
    """Peak RSS (GiB) and elapsed wall time (s) from ``/usr/bin/time -v`` output."""
    out = {}
    m = re.search(r"Maximum resident set size \(kbytes\): (\d+)", text)
    if m:
        out["peak_rss_gib"] = int(m.group(1)) / 2**20
    m = re.search(r"Elapsed \(wall clock\) time \(h:mm:ss or m:ss\): ([\d:.]+)", text)
    if m:
        parts = [float(x) for x in m.group(1).split(":")]
        out["time_v_wall_s"] = sum(v * 60.0**i for i, v in enumerate(reversed(parts)))
    return out


def run_mission(cfg, workdir: Path) -> dict:
    """``gsc-harmonic run`` of ``cfg`` in a fresh process: wall time, peak RSS, the run's stage timings."""
    from gsc_harmonic.config import config_to_toml

    workdir.mkdir(parents=True, exist_ok=True)
    conf, out = workdir / "config.toml", workdir / "run"
    conf.write_text(config_to_toml(cfg))
    cli = [sys.executable, "-m", "gsc_harmonic.cli", "run", str(conf), "--out", str(out), "--no-figures"]
    timev = shutil.which("time") and Path("/usr/bin/time").exists()
    cmd = ["/usr/bin/time", "-v", *cli] if timev else cli
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, check=False)
    wall = time.perf_counter() - t0
    if proc.returncode != 0:
        raise RuntimeError(f"gsc-harmonic run failed ({proc.returncode}):\n{proc.stderr[-4000:]}")
    res = dict(wall_s=wall, command=" ".join(cli), **(_time_v(proc.stderr) if timev else {}))
    if "peak_rss_gib" not in res:  # the largest child's peak (this process started no other big child)
        res["peak_rss_gib"] = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 2**20
    res["peak_rss_source"] = "/usr/bin/time -v" if timev else "resource.RUSAGE_CHILDREN"
    summary = json.loads((out / "summary.json").read_text())
    res["timings_s"] = _find(summary, "timings_s") or {}
    res["samples"] = _find(summary, "samples")
    return res


def _find(d, key: str):
    """The first value of ``key`` anywhere in a nested dict (summary.json's layout may grow)."""
    if isinstance(d, dict):
        if key in d:
            return d[key]
        for v in d.values():
            hit = _find(v, key)
            if hit is not None:
                return hit
    return None


def extrapolate(measured: dict, days: float) -> dict:
    """The year from a shorter run: pattern, sky and set-up once, the streaming time x year / days."""
    t = measured["timings_s"]
    once = t.get("pattern_sky_s", 0.0) + t.get("engine_setup_s", 0.0)
    stream = t.get("total_s", measured["wall_s"] - once)
    f = YEAR_DAYS / days
    rest = measured["wall_s"] - once - stream  # start-up, imports, product writing
    return {"EXTRAPOLATED_year_wall_s": once + rest + stream * f, "EXTRAPOLATED_stream_factor": f,
            "extrapolation_note": f"EXTRAPOLATED from {days} days: the stream time (total_s) x {f:.2f}, "
                                  "pattern/sky/set-up/start-up once; the short run's set-up used its own "
                                  "(smaller) npoints; peak memory not scaled (flat in length)"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--days", type=float, default=YEAR_DAYS, help="mission length measured (days; default a year)")
    ap.add_argument("--nside", type=int, default=1024, help="sky.nside of the Galaxy")
    ap.add_argument("--fwhm-arcmin", type=float, default=10.0, help="sky.fwhm_arcmin of the Galaxy")
    ap.add_argument("--target", type=float, default=1e-3, help="planner target, fraction of each region's peak")
    ap.add_argument("--lmax-ref", type=int, default=1535, help="accuracy model's band limit (see the docstring)")
    ap.add_argument("--kmax-ref", type=int, default=256)
    ap.add_argument("--output-nside", type=int, default=None, help="output.nside (default: the configuration's)")
    ap.add_argument("--reuse-plan", type=Path, default=None,
                    help="take the planner's choice from an earlier run's JSON instead of planning again")
    ap.add_argument("--label", default="", help="e.g. 'shared machine, provisional'")
    ap.add_argument("--tmp", type=Path, default=None, help="run directory (default: a new one in /tmp)")
    ap.add_argument("--keep", action="store_true", help="keep the run directory")
    ap.add_argument("--out", type=Path, default=Path("validate-out/benchmark_realistic_year"))
    args = ap.parse_args()

    import ducc0
    import healpy

    report: dict = {"label": args.label, "args": {k: str(v) for k, v in vars(args).items()},
                    "machine": {"cpus": os.cpu_count(), "ducc0": ducc0.__version__, "healpy": healpy.__version__,
                                "loadavg_start": os.getloadavg()}}
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "benchmark_realistic_year.json"

    def save() -> None:  # after every step, so that an interrupted benchmark keeps what it measured
        report["machine"]["loadavg_now"] = os.getloadavg()
        tmp = path.with_suffix(".json.tmp")
        tmp.write_text(json.dumps(report, indent=2, default=float) + "\n")
        os.replace(tmp, path)

    work = args.tmp or Path(tempfile.mkdtemp(prefix="gsc_realistic_year_", dir="/tmp"))
    try:
        if args.reuse_plan is None:
            report["planner"] = plan_year(args)
        else:
            report["planner"] = {**json.loads(args.reuse_plan.read_text())["planner"], "reused_from": str(args.reuse_plan)}
            print(f"[planner] reused from {args.reuse_plan}", flush=True)
        save()
        settings = {"lmax": report["planner"]["lmax"], "kmax": report["planner"]["kmax"]}
        year_cfg = make_config(YEAR_DAYS, args.nside, args.fwhm_arcmin, args.output_nside, settings)
        run_cfg = replace(year_cfg, scan=replace(year_cfg.scan, mission_days=float(args.days)))
        from gsc_harmonic.pipeline.mission import mission_npoints
        from gsc_harmonic.scan.from_config import scan_from_config

        n_run = mission_npoints(scan_from_config(run_cfg.scan), False)
        report["predicted_year"] = run_predictions(year_cfg, settings, report["planner"]["n_samples_year"])
        report["predicted_run"] = run_predictions(run_cfg, settings, n_run)
        save()
        for key in ("predicted_year", "predicted_run"):
            r = report[key]
            print(f"[{key}] {r['n_samples']:.4g} samples: interpolators set-up {r['setup_s']:.1f} s + "
                  f"interpolation {r['interpol_s']:.1f} s; run peak {r['peak_gib']:.2f} GiB ({r['peak_stage']})",
                  flush=True)
        m = run_mission(run_cfg, work)
        report["measured"] = {"days": args.days, **m}
        if abs(args.days - YEAR_DAYS) > 1e-9:
            report["measured"].update(extrapolate(m, args.days))
        year_wall = report["measured"].get("EXTRAPOLATED_year_wall_s", m["wall_s"])
        report["verdict"] = {"year_wall_s": year_wall, "year_wall_is_extrapolated": args.days < YEAR_DAYS,
                             "wall_target_s": TARGET_WALL_S, "wall_ok": year_wall <= TARGET_WALL_S,
                             "peak_gib": m["peak_rss_gib"], "memory_target_gib": TARGET_GIB,
                             "memory_ok": m["peak_rss_gib"] <= TARGET_GIB}
        save()
        t = m["timings_s"]
        print(f"[measured, {args.days} d{', ' + args.label if args.label else ''}] wall {m['wall_s']:.1f} s "
              f"(pattern+sky {t.get('pattern_sky_s', float('nan')):.1f} s, set-up "
              f"{t.get('engine_setup_s', float('nan')):.1f} s, stream {t.get('total_s', float('nan')):.1f} s, "
              f"interpolation {t.get('interpol_s', float('nan')):.1f} s), peak RSS {m['peak_rss_gib']:.2f} GiB"
              + (f"; EXTRAPOLATED year {year_wall:.0f} s" if args.days < YEAR_DAYS else ""), flush=True)
    finally:
        save()
        print(f"wrote {path}")
        if not args.keep and args.tmp is None:
            shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
