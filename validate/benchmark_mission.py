"""Benchmark: the full-mission harmonic path (planck scan -> engine -> HDF5 + maps) at 32.5 Hz.

Numbers are measured here, printed and saved as JSON; nothing is asserted.

    python validate/benchmark_mission.py                       # everything, one detector-year
    python validate/benchmark_mission.py --days 30             # 30 days measured, the year extrapolated
    python validate/benchmark_mission.py --only ratio threads

Parts (``--only`` picks some):

* ``ratio``: samples/s of the end-to-end mission path (``stream_mission``: pointing
  generation, all regions' interpolation, pixels, running maps, HDF5) against the bare
  ``ducc0.totalconvolve.Interpolator.interpol`` calls of the same interpolators on the same
  pointings, split into the same calls as the mission's (one per region and 24-period chunk,
  2.8e6 samples), in the same process.  Maps only, and with float32 TOD (gzip, the time
  line's default).  The engine's ``convolve_pointing`` on the same calls is timed too
  (``engine_alone``): mission / engine alone is what the mission's stages add to its own
  interpolation, and engine alone / bare (nearly the same work) shows how far two timings of
  one workload scatter on the machine.  With ``--ratio-short-days`` also the marginal ratio,
  the added samples' rate between a short and a long mission (what a run pays once left out).
  Each part's minor page faults and system CPU time per sample are recorded too (``usage_median``):
  the engine, built before any of them, keeps freed heap (``HarmonicEngine(heap_trim_gib)``), so
  bare and mission run alike from the first repeat on.
* ``year_off``: one detector (the paper's 30 GHz horn), ``--days`` of mission (default a
  year = 1.0257e9 samples), three regions at the planner's per-region lmax / kmax for 1e-3
  of each region's peak (``--settings configured``: the configuration's) and
  epsilon = 1e-5, ring-set reuse off: maps only, and with float32 TOD (``--tod``).  Wall time
  and peak RSS (``ru_maxrss``) in a fresh process per run.  Targets: <= 10 min, <= 8 GiB.
  With ``--days`` shorter than a year the year is extrapolated (labelled so) from the
  measured rate, set-up excluded from the rate.
* ``year_on``: the same with ring-set reuse on (always a full year unless ``--days-on``).
  Target <= 1 min.
* ``threads``: samples/s of the reuse-off path with 1 and 2 threads (``--thread-days``).
* ``length``: samples/s and peak RSS against mission length (``--lengths`` days).
* ``tod_sizes`` (not in the default set): stored bytes of each region's float32 TOD, gzip (with shuffle;
  the writer's ISA-L streams) against none, for the ratio's four cases (32.5, 32.51, 32.5123 Hz stepped,
  32.5 Hz continuous), ``--sizes-days`` of one detector: how much the time line's repetition lets gzip save.

Outputs go under ``--tmp`` (default a fresh directory in /tmp) and are deleted afterwards
unless ``--keep``.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

YEAR_DAYS = 365.25


def _rss_gib() -> float:
    """Peak resident set of this process, GiB: VmHWM of /proc/self/status where there is one.

    Not ``ru_maxrss``: a child started by ``subprocess`` (vfork + exec) inherits its
    parent's peak there, which made every run report the parent's ~1-1.6 GiB.
    """
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 2**20
    except OSError:
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20


#: per-region (lmax, kmax) of every run: set by main() from the planner (``--settings planner``,
#: the issue's "lmax/kmax chosen by the planner for <= 1e-3 of each region's peak") or left to
#: the configuration's engine.lmax / engine.kmax (``--settings configured``)
SETTINGS: dict = {}


def _cfg(days: float, *, reuse: bool, tod: str, nthreads: int = 0, chunk: int = 24, detectors: int = 1,
         settings: dict | None = None):
    from gsc_harmonic.config import RunConfig, apply_overrides

    det = ["scan.detector_names=['lfi30_a']", "scan.detector_theta_b_deg=[5.62]",
           "scan.detector_phi_b_deg=[126.03]", "scan.detector_psi_pol_deg=[0.0]"] if detectors == 1 else []
    items = ["scan.preset=planck", f"scan.mission_days={days!r}", f"mission.chunk_periods={chunk}",
             f"mission.ring_set_reuse={'true' if reuse else 'false'}",
             f"mission.write_tod={'false' if tod == 'none' else 'true'}",
             f"mission.tod_precision={'float64' if tod == 'none' else tod}", f"engine.nthreads={nthreads}", *det]
    settings = SETTINGS if settings is None else settings
    if settings:
        items += [f"engine.lmax={list(settings['lmax'])}", f"engine.kmax={list(settings['kmax'])}"]
    return apply_overrides(RunConfig(), items)


def planner_settings(target: float = 1e-3) -> dict:
    """The planner's cheapest per-region (lmax, kmax) for ``target`` on the one-detector year, reuse off."""
    from gsc_harmonic.planner import plan

    p = plan(_cfg(YEAR_DAYS, reuse=False, tod="none", settings={}), target=target)
    return {"source": f"planner, target {target:g} of each region's peak", "regions": [r.region for r in p.rows],
            "lmax": [r.lmax for r in p.rows], "kmax": [r.kmax for r in p.rows],
            "predicted_error": [r.predicted_error for r in p.rows],
            "predicted_interpol_s_year": [r.interpol_s for r in p.rows]}


def single(spec: dict) -> dict:
    """One mission in this process (run_mission's path: engine once, then stream_mission); timings, peak RSS.

    The interpolators get the ``npoints`` hint of a full year (``spec["hint_days"]``), so that a
    shortened run uses the same interpolation set-up as the year it is extrapolated to.
    """
    from gsc_harmonic.convolve.harmonic import HarmonicEngine
    from gsc_harmonic.pipeline.mission import mission_npoints, stream_mission
    from gsc_harmonic.scan.from_config import scan_from_config
    from gsc_harmonic.pipeline.paper_run import build_regions, build_sky, harmonic_settings

    cfg = _cfg(spec["days"], reuse=spec["reuse"], tod=spec["tod"], nthreads=spec.get("nthreads", 0),
               chunk=spec.get("chunk", 24), settings=spec.get("settings", {}))
    cfg = replace(cfg, mission=replace(cfg.mission, compression=spec.get("compression", cfg.mission.compression)))
    out = Path(spec["out"])
    out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    scan = scan_from_config(cfg.scan)
    regions, sky = build_regions(cfg.beam), build_sky(cfg.sky)
    t1 = time.perf_counter()
    hint_scan = scan_from_config(replace(cfg.scan, mission_days=spec.get("hint_days", spec["days"])))
    hint = mission_npoints(hint_scan, spec["reuse"])
    engine = HarmonicEngine(sky, regions, harmonic_settings(cfg), npoints=hint)
    t2 = time.perf_counter()
    res = stream_mission(scan, engine, out / "mission.h5", options=cfg.mission, nside=cfg.output.nside,
                         progress=spec.get("progress", False), nthreads=cfg.engine.nthreads)
    wall = time.perf_counter() - t0
    size = sum(p.stat().st_size for p in out.iterdir() if p.is_file())
    t = res.timings
    stream = t["total_s"]
    return dict(spec=spec, wall_s=wall, stream_s=stream, setup_s=t2 - t1, pattern_sky_s=t1 - t0,
                npoints_hint=hint, samples=res.samples, computed_samples=res.computed_samples, layout=res.layout,
                samples_per_s=res.samples / stream, computed_per_s=res.computed_samples / stream,
                peak_rss_gib=_rss_gib(), output_bytes=size,
                stages_s={k: t[k] for k in ("pointing_s", "interpol_s", "maps_s", "write_s", "commit_s")},
                engine_timings=engine.timings)


def _run_fresh(spec: dict) -> dict:
    """:func:`single` in a fresh interpreter (so that ru_maxrss is this run's)."""
    cmd = [sys.executable, __file__, "--single", json.dumps(spec)]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"benchmark run failed: {spec}\n{proc.stderr[-4000:]}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def ratio(days: float, tmp: Path, repeats: int = 3, sample_rate: float = 32.5,
          axis_motion: str = "stepped", short_days: float | None = None, tod_compression: str = "auto") -> dict:
    """End-to-end mission rate vs bare interpol on the same pointings, same interpolators.

    ``sample_rate`` (Hz) other than a multiple of 1/60 Hz gives phases that do not repeat
    (e.g. 32.51 Hz: 1950.6 samples per spin), so every sample's pointing is computed; so
    does ``axis_motion = "continuous"``.  With ``short_days``, every repeat also runs a
    ``short_days`` mission, and the marginal ratio (the added samples' rate, without the
    costs a run pays once: opening the file, the plan, the final maps) is
    (bare(days) - bare(short_days)) / (mission(days) - mission(short_days)).
    ``tod_compression``: ``mission.compression`` of the float32 TOD run ("auto": gzip level 1).
    """
    from gsc_harmonic.config import MissionConfig, apply_overrides
    from gsc_harmonic.convolve.harmonic import HarmonicEngine
    from gsc_harmonic.pipeline.mission import stream_mission
    from gsc_harmonic.scan.from_config import scan_from_config
    from gsc_harmonic.pipeline.paper_run import build_regions, build_sky, harmonic_settings

    overrides = [f"scan.sample_rate_hz={float(sample_rate)!r}", f"scan.axis_motion={axis_motion!r}"]
    cfg = apply_overrides(_cfg(days, reuse=False, tod="none"), overrides)
    regions, sky = build_regions(cfg.beam), build_sky(cfg.sky)
    t0 = time.perf_counter()
    year = scan_from_config(replace(cfg.scan, mission_days=YEAR_DAYS)).n_samples
    engine = HarmonicEngine(sky, regions, harmonic_settings(cfg), npoints=year)  # the year's set-up
    setup = time.perf_counter() - t0

    def case(n_days: float) -> dict:
        """The scan of ``n_days``, its pointings and its bare and mission runs."""
        scan = scan_from_config(replace(cfg.scan, mission_days=float(n_days)))
        ptg = scan.pointing(0, scan.n_samples, scan.detectors[0], nthreads=0)
        # the calls the mission makes: one per region and mission chunk (24 periods, 2.8e6 samples,
        # at most engine.chunk each), on the same pointings
        first = scan.period_first_sample(np.minimum(np.arange(0, scan.n_periods + 24, 24), scan.n_periods))
        calls = [(int(a), int(b)) for a, b in zip(first[:-1], first[1:]) if b > a]

        def bare() -> dict:
            per = {}
            for r in engine.regions:
                interp = engine._interp[r.name]  # the very ducc0 Interpolator the engine calls
                t0 = time.perf_counter()
                for a, b in calls:
                    for lo in range(a, b, engine.chunk):
                        interp.interpol(ptg[lo:min(b, lo + engine.chunk)])
                per[r.name] = time.perf_counter() - t0
            return per

        def engine_alone() -> float:  # the engine's interpolation of the same calls, nothing else
            t0 = time.perf_counter()
            for a, b in calls:
                engine.convolve_pointing(ptg[a:b], check=False)
            return time.perf_counter() - t0

        def mission(tod: str) -> dict:
            opts = MissionConfig(ring_set_reuse=False, write_tod=tod != "none", tod_precision="float32",
                                 chunk_periods=24, compression=tod_compression)
            res = stream_mission(scan, engine, tmp / f"ratio_{tod}.h5", options=opts, progress=False)
            return res.timings

        return dict(scan=scan, bare=bare, mission=mission, engine_alone=engine_alone)

    def run(c: dict) -> dict:
        n, usage = c["scan"].n_samples, {}

        def timed(name: str, work):
            """work(), and its minor page faults and system CPU ns per sample in usage[name]."""
            r0 = resource.getrusage(resource.RUSAGE_SELF)
            out = work()
            r1 = resource.getrusage(resource.RUSAGE_SELF)
            usage[name] = {"faults_per_sample": (r1.ru_minflt - r0.ru_minflt) / n,
                           "sys_ns_per_sample": (r1.ru_stime - r0.ru_stime) / n * 1e9}
            return out

        b = timed("bare", c["bare"])
        alone = timed("engine_alone", c["engine_alone"])
        m0 = timed("maps_only", lambda: c["mission"]("none"))
        m1 = timed("tod_float32", lambda: c["mission"]("float32"))
        return dict(bare_s=sum(b.values()), bare_per_region_s=b, engine_alone_s=alone, maps_only=m0, tod_float32=m1,
                    ratio_maps_only=sum(b.values()) / m0["total_s"], ratio_tod_float32=sum(b.values()) / m1["total_s"],
                    ratio_maps_only_vs_engine_alone=alone / m0["total_s"], usage=usage)

    long_case = case(days)
    scan = long_case["scan"]
    short_case = case(short_days) if short_days else None
    out = {"days": days, "short_days": short_days, "samples": scan.n_samples, "engine_setup_s": setup,
           "repeats": repeats, "sample_rate_hz": float(sample_rate), "axis_motion": axis_motion,
           "tod_compression": tod_compression,
           "phases_repeat": bool(scan.phases_repeat)}
    if short_case is not None:
        out["short_samples"] = short_case["scan"].n_samples
    # interleaved repeats: the machine's load drifts, so each ratio pairs neighbouring runs
    runs, short_runs = [], []
    for _ in range(repeats):
        if short_case is not None:
            short_runs.append(run(short_case))
        runs.append(run(long_case))
    out["runs"] = runs
    med = lambda rows, key: float(np.median([r[key] for r in rows]))
    out["ratio_maps_only_median"] = med(runs, "ratio_maps_only")
    out["ratio_tod_float32_median"] = med(runs, "ratio_tod_float32")
    # fastest of the repeats of each (the machine's load only ever slows a run down)
    fastest = lambda rows, key: min((r[key] if key.endswith("_s") else r[key]["total_s"]) for r in rows)
    out["ratio_maps_only_fastest"] = fastest(runs, "bare_s") / fastest(runs, "maps_only")
    out["ratio_tod_float32_fastest"] = fastest(runs, "bare_s") / fastest(runs, "tod_float32")
    if short_runs:
        out["short_runs"] = short_runs
        seconds = lambda r, key: r[key] if key.endswith("_s") else r[key]["total_s"]

        def marginal(name: str, num: str, den: str) -> None:
            """out[marginal_ratio_<name>_*]: (num(long) - num(short)) / (den(long) - den(short)), paired and fastest."""
            paired = [(seconds(lr, num) - seconds(sr, num)) / (seconds(lr, den) - seconds(sr, den))
                      for sr, lr in zip(short_runs, runs)]
            out[f"marginal_ratio_{name}_paired"] = paired
            out[f"marginal_ratio_{name}_median"] = float(np.median(paired))
            out[f"marginal_ratio_{name}_fastest"] = ((fastest(runs, num) - fastest(short_runs, num))
                                                     / (fastest(runs, den) - fastest(short_runs, den)))

        marginal("maps_only", "bare_s", "maps_only")
        marginal("tod_float32", "bare_s", "tod_float32")
        marginal("maps_only_vs_engine_alone", "engine_alone_s", "maps_only")
        marginal("engine_alone", "bare_s", "engine_alone_s")
    out["bare_samples_per_s_median"] = scan.n_samples / med(runs, "bare_s")
    out["maps_only_samples_per_s_median"] = scan.n_samples / float(np.median([r["maps_only"]["total_s"] for r in runs]))
    out["tod_float32_samples_per_s_median"] = scan.n_samples / float(
        np.median([r["tod_float32"]["total_s"] for r in runs]))
    out["stage_ns_per_sample_last_maps_only"] = {k: v / scan.n_samples * 1e9 for k, v in runs[-1]["maps_only"].items()}
    # the state of the allocator: page faults and system time of each part (the engine keeps freed heap,
    # HarmonicEngine(heap_trim_gib), so from its construction on none of them should fault much)
    out["usage_median"] = {part: {k: float(np.median([r["usage"][part][k] for r in runs])) for k in vals}
                           for part, vals in runs[0]["usage"].items()}
    t0 = time.perf_counter()
    scan.pointing(0, scan.n_samples, scan.detectors[0], nthreads=0)
    out["pointing_only_samples_per_s"] = scan.n_samples / (time.perf_counter() - t0)
    return out


def tod_sizes(days: float, tmp: Path) -> dict:
    """Raw over gzip-filtered bytes of each region's float32 TOD, per case (the ratio's configuration).

    The stored streams are the mission writer's (ISA-L at ``writer.tod_isal_level``, docs/file_formats.md).
    """
    import h5py

    from gsc_harmonic.config import MissionConfig, apply_overrides
    from gsc_harmonic.convolve.harmonic import HarmonicEngine
    from gsc_harmonic.pipeline.mission import stream_mission
    from gsc_harmonic.pipeline.paper_run import build_regions, build_sky, harmonic_settings
    from gsc_harmonic.scan.from_config import scan_from_config

    cfg = _cfg(days, reuse=False, tod="none")
    engine = HarmonicEngine(build_sky(cfg.sky), build_regions(cfg.beam), harmonic_settings(cfg))
    out = {}
    for rate, motion in ((32.5, "stepped"), (32.51, "stepped"), (32.5123, "stepped"), (32.5, "continuous")):
        c = apply_overrides(cfg, [f"scan.sample_rate_hz={rate!r}", f"scan.axis_motion={motion!r}"])
        scan = scan_from_config(replace(c.scan, mission_days=float(days)))
        det = scan.detectors[0].name
        stored = {}
        for comp in ("gzip", "none"):
            opts = MissionConfig(ring_set_reuse=False, write_tod=True, tod_precision="float32", chunk_periods=24,
                                 compression=comp)
            path = tmp / f"sizes_{comp}.h5"
            stream_mission(scan, engine, path, options=opts, progress=False)
            with h5py.File(path, "r") as f:
                stored[comp] = {r: int(f[f"signal/{det}/{r}"].id.get_storage_size()) for r in f[f"signal/{det}"]}
            path.unlink()
        ratios = {r: stored["none"][r] / stored["gzip"][r] for r in stored["none"]}
        out[f"{rate} Hz {motion}"] = {"samples": scan.n_samples, "bytes": stored, "raw_over_gzip": ratios}
    return out


def _extrapolate(r: dict, days: float) -> dict:
    if abs(days - YEAR_DAYS) < 1e-9:
        return {}
    f = YEAR_DAYS / days
    return {"EXTRAPOLATED_year_wall_s": r["pattern_sky_s"] + r["setup_s"] + r["stream_s"] * f,
            "EXTRAPOLATED_year_output_bytes": r["output_bytes"] * f,
            "extrapolation_note": f"measured {days} days; the stream time scaled by {f:.3f}, set-up added once; "
                                  "peak memory does not grow with length (see 'length')"}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--single", help=argparse.SUPPRESS)
    ap.add_argument("--only", nargs="+", default=["ratio", "year_off", "year_on", "threads", "length"],
                    choices=["ratio", "year_off", "year_on", "threads", "length", "tod_sizes"])
    ap.add_argument("--days", type=float, default=YEAR_DAYS, help="mission length of the reuse-off runs (days)")
    ap.add_argument("--days-on", type=float, default=YEAR_DAYS, help="mission length of the reuse-on run (days)")
    ap.add_argument("--chunk-on", type=int, nargs="+", default=[24],
                    help="mission.chunk_periods of the reuse-on runs, one run each (e.g. 24 256)")
    ap.add_argument("--tod", nargs="+", default=["none", "float32"], choices=["none", "float32", "float64"],
                    help="TOD modes of the reuse-off runs ('none' = maps only)")
    ap.add_argument("--compression", default="auto", choices=["auto", "gzip", "lzf", "none"], help="TOD filter")
    ap.add_argument("--settings", default="planner", choices=["planner", "configured"],
                    help="per-region lmax/kmax: the planner's choice for 1e-3 (default) or the configuration's")
    ap.add_argument("--ratio-days", type=float, default=8.0)
    ap.add_argument("--ratio-repeats", type=int, default=3)
    ap.add_argument("--ratio-tod-compression", default="auto", choices=["auto", "gzip", "lzf", "none"],
                    help="mission.compression of the ratio's float32 TOD run")
    ap.add_argument("--ratio-short-days", type=float, default=None,
                    help="also run missions this long and report the marginal ratio (e.g. 1 with --ratio-days 9)")
    ap.add_argument("--ratio-sample-rate", type=float, default=32.5,
                    help="Hz; e.g. 32.51 for phases that do not repeat (every pointing computed)")
    ap.add_argument("--ratio-axis-motion", default="stepped", choices=["stepped", "continuous"])
    ap.add_argument("--thread-days", type=float, default=0.5)
    ap.add_argument("--sizes-days", type=float, default=0.5, help="mission length of the tod_sizes runs (days)")
    ap.add_argument("--lengths", type=float, nargs="+", default=[0.25, 1.0, 3.0])
    ap.add_argument("--tmp", type=Path, default=None, help="output disk (default: a new directory in /tmp)")
    ap.add_argument("--keep", action="store_true")
    ap.add_argument("--out", type=Path, default=Path("validate-out/benchmark_mission"))
    args = ap.parse_args()

    if args.single:
        print(json.dumps(single(json.loads(args.single))))
        return

    tmp = args.tmp or Path(tempfile.mkdtemp(prefix="gsc_mission_bench_", dir="/tmp"))
    tmp.mkdir(parents=True, exist_ok=True)
    import ducc0

    report: dict = {"machine": {"cpus": os.cpu_count(), "ducc0": ducc0.__version__,
                                "loadavg_start": os.getloadavg()}, "args": {k: str(v) for k, v in vars(args).items()}}
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "benchmark_mission.json"

    def save() -> None:  # after every part, so that an interrupted benchmark keeps what it measured
        report["machine"]["loadavg_now"] = os.getloadavg()
        path.write_text(json.dumps(report, indent=2, default=float) + "\n")

    if args.settings == "planner":
        SETTINGS.update(planner_settings())
    else:
        base = _cfg(YEAR_DAYS, reuse=False, tod="none", settings={})
        SETTINGS.update(source="configuration", lmax=[e.lmax for e in base.region_engines()],
                        kmax=[e.kmax for e in base.region_engines()])
    report["settings"] = dict(SETTINGS)
    print(f"[settings] {SETTINGS['source']}: lmax {SETTINGS['lmax']}, kmax {SETTINGS['kmax']}", flush=True)
    try:
        if "ratio" in args.only:
            r = ratio(args.ratio_days, tmp, args.ratio_repeats, args.ratio_sample_rate, args.ratio_axis_motion,
                      args.ratio_short_days, args.ratio_tod_compression)
            report["ratio"] = r
            save()
            print(f"[ratio, {r['sample_rate_hz']} Hz, {r['axis_motion']} axis, phases repeat: {r['phases_repeat']}] "
                  f"{r['samples']:.3g} "
                  f"samples x {r['repeats']} interleaved repeats (medians): bare interpol "
                  f"(3 regions) {r['bare_samples_per_s_median'] / 1e6:.2f} M/s; mission maps-only "
                  f"{r['maps_only_samples_per_s_median'] / 1e6:.2f} M/s (ratio {r['ratio_maps_only_median']:.2f}), "
                  f"with float32 TOD {r['tod_float32_samples_per_s_median'] / 1e6:.2f} M/s "
                  f"(ratio {r['ratio_tod_float32_median']:.2f}); fastest of each: ratio "
                  f"{r['ratio_maps_only_fastest']:.2f} maps only, {r['ratio_tod_float32_fastest']:.2f} with TOD; "
                  f"pointing alone "
                  f"{r['pointing_only_samples_per_s'] / 1e6:.1f} M/s", flush=True)
            print("[ratio, allocator] minor faults, system ns per sample (medians): " + "; ".join(
                f"{part} {u['faults_per_sample']:.4f}, {u['sys_ns_per_sample']:.1f}"
                for part, u in r["usage_median"].items()), flush=True)
            if r["short_days"]:
                print(f"[ratio, marginal {r['short_days']:g} -> {r['days']:g} days] maps only "
                      f"{r['marginal_ratio_maps_only_median']:.3f} (median of paired) / "
                      f"{r['marginal_ratio_maps_only_fastest']:.3f} (fastest of each); with float32 TOD "
                      f"{r['marginal_ratio_tod_float32_median']:.3f} / {r['marginal_ratio_tod_float32_fastest']:.3f}; "
                      f"maps only against the engine's interpolation alone "
                      f"{r['marginal_ratio_maps_only_vs_engine_alone_median']:.3f} / "
                      f"{r['marginal_ratio_maps_only_vs_engine_alone_fastest']:.3f}; engine alone against bare "
                      f"{r['marginal_ratio_engine_alone_median']:.3f} (median of paired)", flush=True)
        if "year_on" in args.only:
            for chunk in args.chunk_on:
                r = _run_fresh(dict(days=args.days_on, reuse=True, tod="float64", out=str(tmp / f"year_on_{chunk}"),
                                    settings=SETTINGS, hint_days=YEAR_DAYS, compression=args.compression,
                                    chunk=chunk))
                r.update(_extrapolate(r, args.days_on))
                report["year_on" if chunk == args.chunk_on[0] else f"year_on_chunk_{chunk}"] = r
                save()
                print(f"[reuse on, {args.days_on} d, chunk_periods {chunk}] wall {r['wall_s']:.1f} s (set-up "
                      f"{r['setup_s']:.1f} s, stream {r['stream_s']:.1f} s), {r['samples']:.4g} samples "
                      f"({r['computed_samples']:.3g} computed), peak RSS {r['peak_rss_gib']:.2f} GiB, output "
                      f"{r['output_bytes'] / 2**20:.0f} MiB", flush=True)
        if "year_off" in args.only:
            for tod in args.tod:
                r = _run_fresh(dict(days=args.days, reuse=False, tod=tod, out=str(tmp / f"year_off_{tod}"),
                                    settings=SETTINGS, hint_days=YEAR_DAYS, compression=args.compression))
                r.update(_extrapolate(r, args.days))
                report[f"year_off_{tod}"] = r
                save()
                extra = (f"; EXTRAPOLATED to a year: {r['EXTRAPOLATED_year_wall_s']:.0f} s"
                         if "EXTRAPOLATED_year_wall_s" in r else "")
                print(f"[reuse off, tod={tod}, {args.days} d] wall {r['wall_s']:.1f} s (set-up {r['setup_s']:.1f} s, "
                      f"stream {r['stream_s']:.1f} s = {r['samples_per_s'] / 1e6:.2f} M samples/s), "
                      f"peak RSS {r['peak_rss_gib']:.2f} GiB, output {r['output_bytes'] / 2**20:.0f} MiB{extra}",
                      flush=True)
                shutil.rmtree(tmp / f"year_off_{tod}", ignore_errors=True)
        if "threads" in args.only:
            report["threads"] = {}
            for nt in (1, 2):
                r = _run_fresh(dict(days=args.thread_days, reuse=False, tod="none", nthreads=nt,
                                    settings=SETTINGS, out=str(tmp / f"threads_{nt}"), hint_days=YEAR_DAYS))
                report["threads"][nt] = r
                save()
                print(f"[threads={nt}, {args.thread_days} d, maps only] {r['samples_per_s'] / 1e6:.2f} M samples/s, "
                      f"set-up {r['setup_s']:.1f} s", flush=True)
        if "tod_sizes" in args.only:
            report["tod_sizes"] = tod_sizes(args.sizes_days, tmp)
            save()
            for case, r in report["tod_sizes"].items():
                print(f"[tod sizes, {args.sizes_days} d, float32] {case}: raw / gzip "
                      + ", ".join(f"{k} {v:.2f}" for k, v in r["raw_over_gzip"].items()), flush=True)
        if "length" in args.only:
            report["length"] = {}
            for d in args.lengths:
                r = _run_fresh(dict(days=d, reuse=False, tod="float32", out=str(tmp / f"length_{d}"),
                                    settings=SETTINGS, hint_days=YEAR_DAYS, compression=args.compression))
                report["length"][d] = r
                save()
                print(f"[length {d} d, float32 TOD] {r['samples']:.3g} samples, {r['samples_per_s'] / 1e6:.2f} M/s, "
                      f"peak RSS {r['peak_rss_gib']:.2f} GiB", flush=True)
    finally:
        save()
        print(f"wrote {path}")
        if not args.keep and args.tmp is None:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
