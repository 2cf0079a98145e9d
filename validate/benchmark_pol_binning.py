"""Benchmark: the polarized bin stage (``maps.pol_binning.bin_pol_streams``) against whole-array sums.

Numbers are measured here, printed and saved as JSON; nothing is asserted.

    python validate/benchmark_pol_binning.py
    python validate/benchmark_pol_binning.py --nside 32 256 1024 --samples 2800000 --repeats 7

The inputs are what a never-repeating mission chunk bins for one detector: ``--samples``
samples whose pixels move along the sky as a scan's do (runs of neighbouring pixels, not
random ones), psi uniform, three streams (the regions).  ``bin_pol_streams`` (blocks in
cache, cos 2psi and sin 2psi from tan psi) is timed against ``whole_array_sums`` below, the
same normal equations summed over the whole arrays with ``numpy.cos`` and ``numpy.sin``
(what the package did before 2026-12-16), with and without two worker threads, interleaved.
Both are checked to agree (1e-12 of the largest sum) before any timing is kept.
"""
from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import Executor, ThreadPoolExecutor
from pathlib import Path

import numpy as np


def whole_array_sums(bins, psi, streams, npix, workers: Executor | None = None):
    """The baseline: (6, npix), (n_streams, 3, npix) with numpy.cos / numpy.sin, one bincount per row."""
    two = 2.0 * psi
    c, s = np.cos(two), np.sin(two)
    rows = [None, c, s, c * c, c * s, s * s] + [w for v in streams for w in (v, v * c, v * s)]
    run = (lambda f, xs: list(map(f, xs))) if workers is None else (lambda f, xs: list(workers.map(f, xs)))
    acc = np.stack(run(lambda w: np.bincount(bins, weights=w, minlength=npix).astype(float), rows))
    return acc[:6], acc[6:].reshape(len(streams), 3, npix)


def scan_like_pixels(rng: np.random.Generator, n: int, nside: int) -> np.ndarray:
    """RING pixels of a great circle swept sample by sample (a scan's coherence), (n,) int64."""
    import healpy as hp

    turns = max(1, n // 120_000)  # ~ one pointing period per 1.2e5 samples, each on its own circle
    omega = np.linspace(0.0, 2 * np.pi * 60 * turns, n, endpoint=False)
    tilt = np.repeat(rng.uniform(0.2, 1.4, turns), -(-n // turns))[:n]
    theta = np.arccos(np.clip(np.sin(tilt) * np.cos(omega), -1, 1))
    phi = np.mod(np.arctan2(np.sin(omega), np.cos(tilt) * np.cos(omega)) + np.repeat(
        rng.uniform(0, 2 * np.pi, turns), -(-n // turns))[:n], 2 * np.pi)
    return hp.ang2pix(nside, theta, phi).astype(np.int64)


def main() -> None:
    from gsc_harmonic.convolve.harmonic import keep_freed_heap
    from gsc_harmonic.io.atomic import write_json
    from gsc_harmonic.maps.pol_binning import bin_pol_streams

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--nside", type=int, nargs="+", default=[32, 256, 1024])
    ap.add_argument("--samples", type=int, default=2_800_000)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--out", type=Path, default=Path("validate-out/benchmark_pol_binning"))
    args = ap.parse_args()

    keep_freed_heap()  # as every HarmonicEngine does
    rng = np.random.default_rng(2026)
    n = args.samples
    psi = rng.uniform(-np.pi, np.pi, n)
    streams = [rng.normal(size=n) for _ in range(3)]
    report = {"samples": n, "streams": 3, "repeats": args.repeats, "cpus": os.cpu_count(), "rows": []}
    with ThreadPoolExecutor(2) as pool:
        for nside in args.nside:
            npix = 12 * nside * nside
            bins = scan_like_pixels(rng, n, nside)
            ata, atd, _ = bin_pol_streams(bins, psi, streams, npix, workers=pool)
            ref_ata, ref_atd = whole_array_sums(bins, psi, streams, npix)
            err = max(np.abs(ata - ref_ata).max() / np.abs(ref_ata).max(),
                      np.abs(atd - ref_atd).max() / np.abs(ref_atd).max())
            if not err <= 1e-12:
                raise SystemExit(f"nside {nside}: bin_pol_streams and the whole-array sums differ by {err:.2e}")
            cases = {"blocked_2_workers": lambda: bin_pol_streams(bins, psi, streams, npix, workers=pool),
                     "whole_array_2_workers": lambda: whole_array_sums(bins, psi, streams, npix, pool),
                     "blocked_serial": lambda: bin_pol_streams(bins, psi, streams, npix),
                     "whole_array_serial": lambda: whole_array_sums(bins, psi, streams, npix)}
            times = {k: [] for k in cases}
            for _ in range(args.repeats):  # interleaved: the machine's speed drifts
                for k, f in cases.items():
                    t0 = time.perf_counter()
                    f()
                    times[k].append(time.perf_counter() - t0)
            row = {"nside": nside, "max_rel_difference": err,
                   "ns_per_sample_median": {k: float(np.median(v)) / n * 1e9 for k, v in times.items()},
                   "ns_per_sample_fastest": {k: min(v) / n * 1e9 for k, v in times.items()}}
            report["rows"].append(row)
            med, fast = row["ns_per_sample_median"], row["ns_per_sample_fastest"]
            print(f"[nside {nside}] ns per sample, median (fastest): " + ", ".join(
                f"{k} {med[k]:.1f} ({fast[k]:.1f})" for k in cases) + f"; agree to {err:.1e}", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"wrote {write_json(args.out / 'benchmark_pol_binning.json', report)}")


if __name__ == "__main__":
    main()
