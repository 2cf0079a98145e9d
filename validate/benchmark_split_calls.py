"""Benchmark: ducc0's own threads in each ``interpol`` call against calls split into pieces on Python threads.

Numbers are measured here, printed and saved as JSON; nothing is asserted.

    python validate/benchmark_split_calls.py                 # 2 days, 12 interleaved repeats
    python validate/benchmark_split_calls.py --days 1 --repeats 20

The configuration is ``benchmark_mission.py``'s ratio (one detector, the planner's lmax/kmax for 1e-3,
32.5 Hz).  Two engines interpolate the same pointings in the same calls (one per 24-period chunk):

* ``ducc0_threads``: ``HarmonicEngine(split_threads=0)``, every region's ``Interpolator`` built and called
  with ducc0's own threads (all cores), one call per region;
* ``split``: ``HarmonicEngine(split_threads=<cores>)``, the interpolators built with one thread and each
  call cut into one contiguous piece per core, every piece going through the three regions on its own
  Python thread (ducc0 releases the GIL): what ``run_mission`` does when it interpolates every sample.

Each repeat runs both in an alternating order; reported are wall and CPU ns per sample (median, fastest)
and the paired ratios ducc0_threads / split (median and quartiles).  The outputs are compared too: the two
builds differ in the last bits only.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchmark_mission as bm  # noqa: E402  (the ratio's configuration and planner settings)


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def measure(days: float, repeats: int) -> dict:
    import ducc0

    from gsc_harmonic.convolve.harmonic import HarmonicEngine
    from gsc_harmonic.pipeline.mission.stream import HEAP_TRIM_GIB
    from gsc_harmonic.pipeline.paper_run import build_regions, build_sky, harmonic_settings
    from gsc_harmonic.scan.from_config import scan_from_config

    ducc0.misc.set_heap_trim_limit(HEAP_TRIM_GIB)  # as stream_mission does
    cfg = bm._cfg(days, reuse=False, tod="none")
    year = scan_from_config(replace(cfg.scan, mission_days=bm.YEAR_DAYS)).n_samples
    sky, regions, settings = build_sky(cfg.sky), build_regions(cfg.beam), harmonic_settings(cfg)
    cores = int(ducc0.misc.thread_pool_size())
    t0 = time.perf_counter()
    own = HarmonicEngine(sky, regions, settings, npoints=year)
    t1 = time.perf_counter()
    split = HarmonicEngine(sky, regions, settings, npoints=year, split_threads=cores)
    t2 = time.perf_counter()
    scan = scan_from_config(replace(cfg.scan, mission_days=float(days)))
    ptg = scan.pointing(0, scan.n_samples, scan.detectors[0], nthreads=0)
    first = scan.period_first_sample(np.minimum(np.arange(0, scan.n_periods + 24, 24), scan.n_periods))
    calls = [(int(a), int(b)) for a, b in zip(first[:-1], first[1:]) if b > a]
    engines = {"ducc0_threads": own, "split": split}

    def run(eng: HarmonicEngine) -> None:
        for a, b in calls:
            eng.convolve_pointing(ptg[a:b], check=False)

    a, b = calls[0]
    x, y = own.convolve_pointing(ptg[a:b], check=False), split.convolve_pointing(ptg[a:b], check=False)
    differ = {k: float(np.abs(x[k] - y[k]).max() / np.abs(x[k]).max()) for k in x}
    n = scan.n_samples
    wall: dict[str, list[float]] = {k: [] for k in engines}
    cpu: dict[str, list[float]] = {k: [] for k in engines}
    for k in range(repeats):
        for name in (list(engines) if k % 2 == 0 else list(engines)[::-1]):
            c0, w0 = _cpu_s(), time.perf_counter()
            run(engines[name])
            wall[name].append((time.perf_counter() - w0) / n * 1e9)
            cpu[name].append((_cpu_s() - c0) / n * 1e9)
    paired = np.array(wall["ducc0_threads"]) / np.array(wall["split"])
    return {"days": days, "samples": n, "calls": len(calls), "threads": cores, "repeats": repeats,
            "setup_s": {"ducc0_threads": t1 - t0, "split": t2 - t1},
            "wall_ns": wall, "cpu_ns": cpu,
            "wall_ns_median": {k: float(np.median(v)) for k, v in wall.items()},
            "wall_ns_fastest": {k: float(min(v)) for k, v in wall.items()},
            "cpu_ns_median": {k: float(np.median(v)) for k, v in cpu.items()},
            "paired_ducc0_over_split": paired.tolist(), "paired_median": float(np.median(paired)),
            "paired_quartiles": [float(q) for q in np.percentile(paired, [25, 75])],
            "max_difference_over_peak": differ}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--days", type=float, default=2.0)
    ap.add_argument("--repeats", type=int, default=12)
    ap.add_argument("--out", type=Path, default=Path("validate-out/benchmark_split_calls"))
    args = ap.parse_args()
    import ducc0

    bm.SETTINGS.update(bm.planner_settings())
    r = measure(args.days, args.repeats)
    report = {"machine": {"cpus": os.cpu_count(), "ducc0": ducc0.__version__, "loadavg_end": os.getloadavg()},
              "settings": dict(bm.SETTINGS), "args": {k: str(v) for k, v in vars(args).items()}, "result": r}
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "benchmark_split_calls.json"
    path.write_text(json.dumps(report, indent=2, default=float) + "\n")
    m, f, c = r["wall_ns_median"], r["wall_ns_fastest"], r["cpu_ns_median"]
    print(f"[split calls, {r['samples']:.3g} samples in {r['calls']} calls x 3 regions, {r['threads']} threads, "
          f"{r['repeats']} repeats] wall ns per sample, median / fastest: ducc0's threads "
          f"{m['ducc0_threads']:.1f} / {f['ducc0_threads']:.1f}, split {m['split']:.1f} / {f['split']:.1f}; "
          f"CPU ns per sample (median): {c['ducc0_threads']:.1f}, {c['split']:.1f}")
    q = r["paired_quartiles"]
    print(f"[split calls] paired ducc0's threads / split: median {r['paired_median']:.3f}, quartiles "
          f"{q[0]:.3f}-{q[1]:.3f}; set-up {r['setup_s']['ducc0_threads']:.2f} s / {r['setup_s']['split']:.2f} s; "
          "largest difference over the peak " + ", ".join(f"{k} {v:.1e}" for k, v in
                                                          r["max_difference_over_peak"].items()))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
