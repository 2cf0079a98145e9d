"""Benchmark (an alternative tried, not adopted): ducc0's own threads in each call against calls split in pieces.

Numbers are measured here, printed and saved as JSON; nothing is asserted.

    python validate/benchmark_split_calls.py                 # 2 days, 12 interleaved repeats
    python validate/benchmark_split_calls.py --days 4 --repeats 16

The configuration is ``benchmark_mission.py``'s ratio (one detector, the planner's lmax/kmax for 1e-3,
32.5 Hz, ring sets off).  Two engines on the same sky, beams and settings:

* ``ducc0_threads``: the project's ``HarmonicEngine``, each region's ``Interpolator`` built and called with
  ducc0's own threads (all cores), one call per region and chunk;
* ``split``: the same, but the interpolators built with one thread, and each call cut into one contiguous
  piece per core, every piece going through the three regions on its own Python thread (ducc0 releases
  the GIL), its outputs copied into one array per region.  It is defined here, not in the package.

Two comparisons, each repeat in an alternating order: the interpolation alone (``convolve_pointing`` on the
mission's calls) and the whole mission (``stream_mission``, maps only).  Reported: wall ns per sample
(median, fastest), CPU ns per sample (median), the paired ratios ducc0_threads / split (median, quartiles)
and both set-ups.  The outputs are compared too: ducc0 interpolates each point on its own, so a split
engine equals a single-threaded build bit for bit, and a multi-threaded build in all but the last bits.
"""
from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchmark_mission as bm  # noqa: E402  (the ratio's configuration and planner settings)

from gsc_harmonic.convolve.harmonic import HarmonicEngine  # noqa: E402


class SplitCalls(HarmonicEngine):
    """A ``HarmonicEngine`` whose calls go in ``threads`` pieces on Python threads (build it with nthreads = 1)."""

    def __init__(self, *args, threads: int, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.pool = ThreadPoolExecutor(max_workers=threads)
        self.threads = threads

    def convolve_pointing(self, ptg, progress=False, *, check=True):
        flat = np.asarray(ptg, dtype=np.float64).reshape(-1, 3)
        n = flat.shape[0]
        if n < self.threads:
            return super().convolve_pointing(ptg, progress, check=check)
        edges = [n * i // self.threads for i in range(self.threads + 1)]
        out = {r.name: np.empty(n) for r in self.regions}

        def piece(a: int, b: int) -> None:
            for r in self.regions:
                out[r.name][a:b] = self._interp[r.name].interpol(flat[a:b])[0]

        list(self.pool.map(piece, edges[:-1], edges[1:]))
        return {k: v.reshape(np.shape(ptg)[:-1]) for k, v in out.items()}


def _cpu_s() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _paired(work: dict, repeats: int, n: int) -> dict:
    """Both workloads ``repeats`` times in alternating order: wall and CPU ns per sample, paired ratios."""
    wall: dict[str, list[float]] = {k: [] for k in work}
    cpu: dict[str, list[float]] = {k: [] for k in work}
    for k in range(repeats):
        for name in (list(work) if k % 2 == 0 else list(work)[::-1]):
            c0, w0 = _cpu_s(), time.perf_counter()
            work[name]()
            wall[name].append((time.perf_counter() - w0) / n * 1e9)
            cpu[name].append((_cpu_s() - c0) / n * 1e9)
    paired = np.array(wall["ducc0_threads"]) / np.array(wall["split"])
    return {"wall_ns": wall, "cpu_ns": cpu,
            "wall_ns_median": {k: float(np.median(v)) for k, v in wall.items()},
            "wall_ns_fastest": {k: float(min(v)) for k, v in wall.items()},
            "cpu_ns_median": {k: float(np.median(v)) for k, v in cpu.items()},
            "paired_ducc0_over_split": paired.tolist(), "paired_median": float(np.median(paired)),
            "paired_quartiles": [float(q) for q in np.percentile(paired, [25, 75])]}


def measure(days: float, repeats: int) -> dict:
    import ducc0

    from gsc_harmonic.config import MissionConfig
    from gsc_harmonic.pipeline.mission import stream_mission
    from gsc_harmonic.pipeline.paper_run import build_regions, build_sky, harmonic_settings
    from gsc_harmonic.scan.from_config import scan_from_config

    cfg = bm._cfg(days, reuse=False, tod="none")
    year = scan_from_config(replace(cfg.scan, mission_days=bm.YEAR_DAYS)).n_samples
    sky, regions, settings = build_sky(cfg.sky), build_regions(cfg.beam), harmonic_settings(cfg)
    one = harmonic_settings(replace(cfg, engine=replace(cfg.engine, nthreads=1)))
    cores = int(ducc0.misc.thread_pool_size())
    t0 = time.perf_counter()
    own = HarmonicEngine(sky, regions, settings, npoints=year)
    t1 = time.perf_counter()
    split = SplitCalls(sky, regions, one, npoints=year, threads=cores)
    t2 = time.perf_counter()
    scan = scan_from_config(replace(cfg.scan, mission_days=float(days)))
    ptg = scan.pointing(0, scan.n_samples, scan.detectors[0], nthreads=0)
    first = scan.period_first_sample(np.minimum(np.arange(0, scan.n_periods + 24, 24), scan.n_periods))
    calls = [(int(a), int(b)) for a, b in zip(first[:-1], first[1:]) if b > a]
    a, b = calls[0]
    x, y = own.convolve_pointing(ptg[a:b], check=False), split.convolve_pointing(ptg[a:b], check=False)
    z = HarmonicEngine(sky, regions, one, npoints=year).convolve_pointing(ptg[a:b], check=False)
    differ = {k: float(np.abs(x[k] - y[k]).max() / np.abs(x[k]).max()) for k in x}
    same_as_one_thread = all(np.array_equal(y[k], z[k]) for k in y)

    def interpolation(eng: HarmonicEngine):
        return lambda: [eng.convolve_pointing(ptg[a:b], check=False) for a, b in calls]

    tmp = Path(tempfile.mkdtemp(prefix="split_calls_"))
    opts = MissionConfig(ring_set_reuse=False, write_tod=False, chunk_periods=24)

    def mission(eng: HarmonicEngine, name: str):
        return lambda: stream_mission(scan, eng, tmp / f"{name}.h5", options=opts, progress=False)

    engines = {"ducc0_threads": own, "split": split}
    n = scan.n_samples
    out = {"days": days, "samples": n, "calls": len(calls), "threads": cores, "repeats": repeats,
           "setup_s": {"ducc0_threads": t1 - t0, "split": t2 - t1},
           "max_difference_over_peak": differ, "split_equals_one_thread_build": bool(same_as_one_thread)}
    out["interpolation"] = _paired({k: interpolation(e) for k, e in engines.items()}, repeats, n)
    out["mission"] = _paired({k: mission(e, k) for k, e in engines.items()}, repeats, n)
    for f in tmp.iterdir():
        f.unlink()
    tmp.rmdir()
    return out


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
    print(f"[split calls] {r['samples']:.3g} samples in {r['calls']} calls x 3 regions, {r['threads']} threads, "
          f"{r['repeats']} repeats; set-up {r['setup_s']['ducc0_threads']:.2f} s (ducc0's threads) / "
          f"{r['setup_s']['split']:.2f} s (one thread); split equals a one-thread build bit for bit: "
          f"{r['split_equals_one_thread_build']}; largest difference from ducc0's threads over the peak "
          + ", ".join(f"{k} {v:.1e}" for k, v in r["max_difference_over_peak"].items()))
    for part in ("interpolation", "mission"):
        p = r[part]
        m, f, c, q = p["wall_ns_median"], p["wall_ns_fastest"], p["cpu_ns_median"], p["paired_quartiles"]
        print(f"[split calls, {part}] wall ns per sample, median / fastest: ducc0's threads "
              f"{m['ducc0_threads']:.1f} / {f['ducc0_threads']:.1f}, split {m['split']:.1f} / {f['split']:.1f}; "
              f"CPU (median) {c['ducc0_threads']:.1f} / {c['split']:.1f}; paired ducc0's threads / split: "
              f"median {p['paired_median']:.3f}, quartiles {q[0]:.3f}-{q[1]:.3f}")
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
