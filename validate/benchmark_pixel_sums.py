"""Benchmark: the per-pixel sums and the bin stage of a time line that is binned sample by sample.

Numbers are measured here, printed and saved as JSON; nothing is asserted.

    python validate/benchmark_pixel_sums.py
    python validate/benchmark_pixel_sums.py --nside 32 128 --repeats 15

The samples are a mission chunk of the paper's 30 GHz scan with a continuously moving axis (the
first detector's 24 pointing periods, 2.8e6 samples, whose pixels never repeat from spin to spin),
and three streams of values there.  Timed, interleaved, in ns per sample (median and fastest of
``--repeats``; the paired ratio is before / after, median of the pairs):

* ``sums``, one thread, the detector's three streams and its hits in one pass: a read-modify-write
  of ``sums[r, p]`` per sample and stream (the previous kernel, defined here) against
  ``maps.pixel_sums.add_streams_at_pixels``, which sums each run of samples in one pixel in
  registers;
* ``bin stage`` on two threads: the previous stage (each stream's statistics as tasks on the
  workers, ``value_stats``, then the one-pass sums of the detector, with the kernel above)
  against ``pipeline.mission.binning.bin_chunk`` (the detector's sums, with the kernel of the
  package, as a task beside the statistics' tasks).

Before any timing, both ways' sums and hits are compared bit for bit with ``numpy.bincount``'s.
"""
from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numba
import numpy as np

REGIONS = ("main", "intermediate", "far")


@numba.njit(nogil=True, error_model="numpy")
def sample_by_sample(bins, streams, sums, hits) -> int:
    """The previous kernel: sums[r, bins[i]] += streams[r][i] and hits[bins[i]] += 1, sample after sample."""
    npix = hits.shape[0]
    for i in range(bins.shape[0]):
        p = bins[i]
        if p < 0 or p >= npix:
            return i
        hits[p] += 1
        for r in range(len(streams)):
            sums[r, p] += streams[r][i]
    return -1


def chunk_inputs(nside: int):
    """The plan, pixels (n,) and streams (one detector, three regions) of the first chunk."""
    from gsc_harmonic.config import MissionConfig
    from gsc_harmonic.pipeline.mission.chunking import ChunkPlan
    from gsc_harmonic.pipeline.mission.pointing import ChunkPointing
    from gsc_harmonic.scan.planck import PlanckScan

    scan = PlanckScan(axis_motion="continuous", mission_duration=2 * 86400.0,
                      detectors=PlanckScan().detectors[:1])
    plan = ChunkPlan.from_scan(scan, MissionConfig(ring_set_reuse=False), nside)
    ptg, pix = ChunkPointing(scan, plan, 2)(0)
    rng = np.random.default_rng(3)
    # smooth along the scan, like a convolved sky, plus a little noise
    sig = {r: np.sin((j + 1) * ptg[:, 0]) * np.cos(ptg[:, 1]) + 1e-3 * rng.standard_normal(pix.size)
           for j, r in enumerate(REGIONS)}
    return plan, pix.copy(), sig


def timed(fn, n: int) -> float:
    t0 = time.perf_counter()
    fn()
    return (time.perf_counter() - t0) / n * 1e9


def main() -> None:
    from gsc_harmonic.io.atomic import write_json
    from gsc_harmonic.maps.pixel_sums import add_streams_at_pixels, value_stats
    from gsc_harmonic.pipeline.mission.binning import bin_chunk

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nside", type=int, nargs="+", default=[32, 128])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--out", type=Path, default=Path("validate-out/benchmark_pixel_sums"))
    args = ap.parse_args()

    report = {"repeats": args.repeats, "cpus": os.cpu_count(), "rows": []}
    with ThreadPoolExecutor(2) as workers:
        for nside in args.nside:
            plan, pix, sig = chunk_inputs(nside)
            n, npix = pix.size, plan.npix
            streams = tuple(sig[r] for r in REGIONS)
            run_length = n / (1 + np.count_nonzero(np.diff(pix)))

            def before_sums():
                sums, hits = np.zeros((3, npix)), np.zeros(npix, dtype=np.int64)
                sample_by_sample(pix, streams, sums, hits)
                return sums, hits

            def after_sums():
                sums, hits = np.zeros((3, npix)), np.zeros(npix, dtype=np.int64)
                add_streams_at_pixels(pix, streams, sums, hits)
                return sums, hits

            def before_stage():
                stats = list(workers.map(value_stats, streams))
                return before_sums(), stats

            def after_stage():
                return bin_chunk(plan, 0, pix, [sig], list(REGIONS), workers)

            want = [np.bincount(pix, weights=v, minlength=npix) for v in streams]
            want_hits = np.bincount(pix, minlength=npix)
            for name, (sums, hits) in (("before", before_sums()), ("after", after_sums()),
                                       ("bin_chunk", after_stage()[:2])):
                sums, hits = sums.reshape(3, npix), hits.reshape(npix)
                if not (all(np.array_equal(a, b) for a, b in zip(sums, want)) and np.array_equal(hits, want_hits)):
                    raise SystemExit(f"nside {nside}: {name}'s sums or hits differ from numpy.bincount's")
            for label, before, after in (("sums, one thread", before_sums, after_sums),
                                         ("bin stage, two threads", before_stage, after_stage)):
                before(), after()  # compiled and warm
                tb, ta = [], []
                for k in range(args.repeats):
                    for which in ((before, after) if k % 2 else (after, before)):
                        (tb if which is before else ta).append(timed(which, n))
                row = {"nside": nside, "what": label, "samples": n, "mean_run_length": run_length,
                       "before_ns_median": float(np.median(tb)), "before_ns_fastest": float(np.min(tb)),
                       "after_ns_median": float(np.median(ta)), "after_ns_fastest": float(np.min(ta)),
                       "paired_before_over_after": float(np.median(np.array(tb) / np.array(ta)))}
                report["rows"].append(row)
                print(f"nside {nside:4d} ({run_length:.1f} samples per run) {label:24s} before "
                      f"{row['before_ns_median']:5.2f} / {row['before_ns_fastest']:5.2f}, after "
                      f"{row['after_ns_median']:5.2f} / {row['after_ns_fastest']:5.2f} ns per sample "
                      f"(median / fastest); paired before / after {row['paired_before_over_after']:.2f}")
    args.out.mkdir(parents=True, exist_ok=True)
    write_json(args.out / "benchmark_pixel_sums.json", report)
    print(f"wrote {args.out / 'benchmark_pixel_sums.json'}")


if __name__ == "__main__":
    main()
