"""Benchmark: repeated interpolation with and without the engine's heap trim limit (``heap_trim_gib``).

Numbers are measured here, printed and saved as JSON; nothing is asserted.

    python validate/benchmark_heap_trim.py                      # 6 fresh processes per setting, interleaved
    python validate/benchmark_heap_trim.py --days 2 --repeats 4 --settings configured

Each run is a fresh interpreter (the limit is process-wide, and what a process already freed decides
what its next allocations fault in).  It builds the engine of ``benchmark_mission.py``'s ratio
(the planck preset's first detector, three regions at the planner's lmax / kmax for 1e-3, or with
``--settings configured`` the preset's own, epsilon 1e-5, all cores) with ``heap_trim_gib`` = the
default (``HEAP_TRIM_GIB``) or None (the C library's own trimming), computes ``--days`` of pointing,
then times ``--passes`` passes of ``convolve_pointing`` over it in the calls a mission makes (one per
24-period chunk, 2.8e6 samples).
Reported per setting: wall ns per sample (median and fastest over the runs, each run's fastest
pass), minor page faults and system CPU ns per sample (``getrusage``) of that pass and of every
pass after the first (the first pass grows the heap either way), and the paired ratio
(None / default) of runs started one after the other.
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

_CHILD = """
import json, resource, sys, time
from dataclasses import replace
import numpy as np
sys.path.insert(0, {here!r})
import benchmark_mission as bm
from gsc_harmonic.convolve.harmonic import HarmonicEngine
from gsc_harmonic.pipeline.paper_run import build_regions, build_sky, harmonic_settings
from gsc_harmonic.scan.from_config import scan_from_config
setting, days, passes, which = sys.argv[1], float(sys.argv[2]), int(sys.argv[3]), sys.argv[4]
if which == "planner":
    bm.SETTINGS.update(bm.planner_settings())
cfg = bm._cfg(days, reuse=False, tod="none")
year = scan_from_config(replace(cfg.scan, mission_days=bm.YEAR_DAYS)).n_samples
kw = {{}} if setting == "default" else {{"heap_trim_gib": None}}
engine = HarmonicEngine(build_sky(cfg.sky), build_regions(cfg.beam), harmonic_settings(cfg), npoints=year, **kw)
scan = scan_from_config(cfg.scan)
ptg = scan.pointing(0, scan.n_samples, scan.detectors[0], nthreads=0)
first = scan.period_first_sample(np.minimum(np.arange(0, scan.n_periods + 24, 24), scan.n_periods))
calls = [(int(a), int(b)) for a, b in zip(first[:-1], first[1:]) if b > a]
rows = []
for _ in range(passes):
    r0, t0 = resource.getrusage(resource.RUSAGE_SELF), time.perf_counter()
    for a, b in calls:
        engine.convolve_pointing(ptg[a:b], check=False)
    t1, r1 = time.perf_counter(), resource.getrusage(resource.RUSAGE_SELF)
    n = scan.n_samples
    rows.append({{"wall_ns": (t1 - t0) / n * 1e9, "faults": (r1.ru_minflt - r0.ru_minflt) / n,
                 "sys_ns": (r1.ru_stime - r0.ru_stime) / n * 1e9, "user_ns": (r1.ru_utime - r0.ru_utime) / n * 1e9}})
print(json.dumps({{"samples": scan.n_samples, "calls": len(calls), "passes": rows,
                  "lmax": [s.lmax for s in engine.settings], "kmax": [s.kmax for s in engine.settings]}}))
"""


def run_child(setting: str, days: float, passes: int, which: str) -> dict:
    """One fresh process: its passes' rows, and the pass it ran fastest."""
    code = _CHILD.format(here=str(HERE))
    proc = subprocess.run([sys.executable, "-c", code, setting, repr(days), str(passes), which], capture_output=True,
                          text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"benchmark_heap_trim: the {setting} run failed\n{proc.stderr[-4000:]}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    out["fastest"] = min(out["passes"], key=lambda r: r["wall_ns"])
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--days", type=float, default=2.0)
    ap.add_argument("--passes", type=int, default=3, help="timed passes over the pointing per process")
    ap.add_argument("--repeats", type=int, default=6, help="fresh processes per setting, interleaved")
    ap.add_argument("--settings", choices=["planner", "configured"], default="planner",
                    help="per-region lmax/kmax: the planner's for 1e-3 (the ratio's) or the preset's configured ones")
    ap.add_argument("--out", type=Path, default=Path("validate-out/benchmark_heap_trim"))
    args = ap.parse_args()

    from gsc_harmonic.io.atomic import write_json

    runs: dict[str, list[dict]] = {"default": [], "none": []}
    t_start = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
    for i in range(args.repeats):
        for setting in (("default", "none") if i % 2 == 0 else ("none", "default")):
            runs[setting].append(run_child(setting, args.days, args.passes, args.settings))
            f = runs[setting][-1]["fastest"]
            print(f"run {i} {setting:8s} {f['wall_ns']:6.1f} ns/sample  faults {f['faults']:.4f}/sample  "
                  f"system {f['sys_ns']:5.1f} ns/sample", flush=True)
    summary = {}
    for setting, rows in runs.items():
        wall = [r["fastest"]["wall_ns"] for r in rows]
        summary[setting] = {"wall_ns_median": float(np.median(wall)), "wall_ns_fastest": float(min(wall)),
                            "faults_per_sample_median": float(np.median([r["fastest"]["faults"] for r in rows])),
                            "sys_ns_median": float(np.median([r["fastest"]["sys_ns"] for r in rows])),
                            "faults_per_sample_after_first_pass_max": float(max(p["faults"] for r in rows
                                                                                for p in r["passes"][1:]))}
    paired = [n["fastest"]["wall_ns"] / d["fastest"]["wall_ns"] for n, d in zip(runs["none"], runs["default"])]
    report = {"machine": {"cpus": os.cpu_count(), "loadavg_end": os.getloadavg()}, "started": t_start,
              "settings": args.settings, "days": args.days, "passes": args.passes, "repeats": args.repeats,
              "samples": runs["default"][0]["samples"], "calls": runs["default"][0]["calls"],
              "lmax": runs["default"][0]["lmax"], "kmax": runs["default"][0]["kmax"], "summary": summary,
              "paired_none_over_default": paired, "paired_median": float(np.median(paired)), "runs": runs}
    for setting, s in summary.items():
        print(f"{setting:8s} wall median {s['wall_ns_median']:.1f} / fastest {s['wall_ns_fastest']:.1f} ns per sample, "
              f"faults {s['faults_per_sample_median']:.4f} per sample (after the first pass at most "
              f"{s['faults_per_sample_after_first_pass_max']:.4f}), system {s['sys_ns_median']:.1f} ns per sample")
    print(f"paired (none / default): median {report['paired_median']:.3f}, "
          f"range {min(paired):.3f}-{max(paired):.3f}")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / f"benchmark_heap_trim_{args.settings}.json"
    write_json(path, report)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
