"""Benchmark: the highest end-to-end rate against bare ducc0 that any time-line mission can reach here.

Numbers are measured here, printed and saved as JSON; nothing is asserted.

    python validate/benchmark_ceiling.py                    # 4 days, 8 interleaved repeats
    python validate/benchmark_ceiling.py --days 4 --repeats 12

``benchmark_mission.py --only ratio`` compares ``stream_mission`` with the bare
``ducc0.totalconvolve.Interpolator.interpol`` calls of the same interpolators on the same pointings.
Whatever a mission does besides those calls, it must at least

* write each call's pointings (n, 3) float64 into the array ducc0 reads (24 bytes per sample), however
  cheaply it computes them, and
* read each region's output once (8 bytes per sample and region) to bin it.

This script times exactly that much: the same calls (one per region and 24-period chunk of the
configuration ``benchmark_mission.py`` uses, the planner's lmax/kmax for 1e-3), each call's pointings
first copied from a precomputed array into a reused buffer (``numpy.copyto``, on both cores) and every
output then read once (its sum, ``numpy.add.reduce``, the cheapest read; the regions on both cores),
against the bare calls on the precomputed pointings.  Its ratio bare / (bare + copy + read) is an upper
bound for ``benchmark_mission.py``'s ratio on this machine: a mission whose pointing and maps cost nothing
beyond that traffic would reach it.
``benchmark_mission.py``'s bare loop calls one region's interpolator on every chunk before the next
region's; a mission (and the copy-and-read workload here) calls every region on one chunk before the
next chunk, so each interpolator finds less of its data in the caches.  The bare calls in that order
are timed too (``bare_mission_order``), to show what the order alone costs.
Each repeat runs the workloads in a rotated order (the machine's load drifts); medians of the paired
ratios and the fastest of each are reported.  The copies and reads are also timed alone.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchmark_mission as bm  # noqa: E402  (the ratio's configuration and planner settings)


def measure(days: float, repeats: int, sample_rate: float, axis_motion: str) -> dict:
    """Bare calls, the least a mission adds (copy in, read out) and both alone, ns per sample, per repeat."""
    from gsc_harmonic.config import apply_overrides
    from gsc_harmonic.convolve.harmonic import HarmonicEngine
    from gsc_harmonic.pipeline.paper_run import build_regions, build_sky, harmonic_settings
    from gsc_harmonic.scan.from_config import scan_from_config

    overrides = [f"scan.sample_rate_hz={float(sample_rate)!r}", f"scan.axis_motion={axis_motion!r}"]
    cfg = apply_overrides(bm._cfg(days, reuse=False, tod="none"), overrides)
    year = scan_from_config(replace(cfg.scan, mission_days=bm.YEAR_DAYS)).n_samples
    engine = HarmonicEngine(build_sky(cfg.sky), build_regions(cfg.beam), harmonic_settings(cfg), npoints=year)
    scan = scan_from_config(replace(cfg.scan, mission_days=float(days)))
    ptg = scan.pointing(0, scan.n_samples, scan.detectors[0], nthreads=0)
    first = scan.period_first_sample(np.minimum(np.arange(0, scan.n_periods + 24, 24), scan.n_periods))
    calls = [(int(lo), int(min(b, lo + engine.chunk))) for a, b in zip(first[:-1], first[1:])
             for lo in range(int(a), int(b), engine.chunk)]
    interps = [engine._interp[r.name] for r in engine.regions]  # the very interpolators the engine calls
    buf = np.empty((max(b - a for a, b in calls), 3))
    n_threads = os.cpu_count() or 1
    pool = ThreadPoolExecutor(max_workers=n_threads)

    def copy_in(a: int, b: int) -> None:
        edges = np.linspace(a, b, n_threads + 1).astype(np.int64)
        list(pool.map(lambda lo, hi: np.copyto(buf[lo - a:hi - a], ptg[lo:hi]), edges[:-1], edges[1:]))

    def read_out(outs: list) -> None:
        list(pool.map(lambda o: np.add.reduce(o[0]), outs))

    def bare() -> None:  # benchmark_mission.py's order: one region's calls, then the next region's
        for it in interps:
            for a, b in calls:
                it.interpol(ptg[a:b])

    def bare_mission_order() -> None:  # the mission's: every region on one chunk, then the next chunk
        for a, b in calls:
            for it in interps:
                it.interpol(ptg[a:b])

    def least() -> None:
        for a, b in calls:
            copy_in(a, b)
            read_out([it.interpol(buf[:b - a]) for it in interps])

    sample_outs = [it.interpol(ptg[calls[0][0]:calls[0][1]]) for it in interps]

    def copy_alone() -> None:
        for a, b in calls:
            copy_in(a, b)

    def read_alone() -> None:  # one call's outputs, read once per call (the same bytes per sample)
        for _ in calls:
            read_out(sample_outs)

    work = {"bare": bare, "bare_mission_order": bare_mission_order, "least": least, "copy_alone": copy_alone,
            "read_alone": read_alone}
    for f in work.values():  # compile, fault in the buffers
        f()
    n = scan.n_samples
    n_read = len(calls) * (calls[0][1] - calls[0][0])
    rows = []
    names = list(work)
    for k in range(repeats):
        row = {}
        for name in names[k % len(names):] + names[:k % len(names)]:
            t0 = time.perf_counter()
            work[name]()
            row[name] = (time.perf_counter() - t0) / (n_read if name == "read_alone" else n) * 1e9
        rows.append(row)
    pool.shutdown()
    med = {k: float(np.median([r[k] for r in rows])) for k in work}
    fast = {k: float(min(r[k] for r in rows)) for k in work}
    paired = [r["bare"] / r["least"] for r in rows]
    return {"days": days, "samples": n, "calls": len(calls), "sample_rate_hz": sample_rate, "axis_motion": axis_motion,
            "threads": n_threads, "repeats": repeats, "ns_per_sample": rows, "median_ns": med, "fastest_ns": fast,
            "ceiling_ratio_paired": paired, "ceiling_ratio_median": float(np.median(paired)),
            "ceiling_ratio_fastest": fast["bare"] / fast["least"]}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--days", type=float, default=4.0)
    ap.add_argument("--repeats", type=int, default=8)
    ap.add_argument("--sample-rate", type=float, default=32.5, help="Hz (the pointings' values do not matter)")
    ap.add_argument("--axis-motion", default="stepped", choices=["stepped", "continuous"])
    ap.add_argument("--out", type=Path, default=Path("validate-out/benchmark_ceiling"))
    args = ap.parse_args()
    import ducc0

    bm.SETTINGS.update(bm.planner_settings())
    r = measure(args.days, args.repeats, args.sample_rate, args.axis_motion)
    report = {"machine": {"cpus": os.cpu_count(), "ducc0": ducc0.__version__, "loadavg_end": os.getloadavg()},
              "settings": dict(bm.SETTINGS), "args": {k: str(v) for k, v in vars(args).items()}, "ceiling": r}
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "benchmark_ceiling.json"
    path.write_text(json.dumps(report, indent=2, default=float) + "\n")
    m, f = r["median_ns"], r["fastest_ns"]
    print(f"[ceiling, {r['samples']:.3g} samples in {r['calls']} calls x 3 regions, {r['repeats']} repeats] ns per "
          f"sample, median / fastest: bare {m['bare']:.1f} / {f['bare']:.1f}; bare in the mission's order "
          f"{m['bare_mission_order']:.1f} / {f['bare_mission_order']:.1f}; bare + copy in + read out "
          f"{m['least']:.1f} / {f['least']:.1f}; copy alone {m['copy_alone']:.2f} / {f['copy_alone']:.2f}; "
          f"read alone {m['read_alone']:.2f} / {f['read_alone']:.2f}")
    print(f"[ceiling] highest reachable ratio: {r['ceiling_ratio_median']:.3f} (median of paired), "
          f"{r['ceiling_ratio_fastest']:.3f} (fastest of each); paired "
          + " ".join(f"{v:.3f}" for v in r["ceiling_ratio_paired"]))
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
