"""Benchmark: the Planck-like scan's pointing generator, per case, and the per-sample pieces it is made of.

Numbers are measured here, printed and saved as JSON; nothing is asserted.

    python validate/benchmark_pointing.py
    python validate/benchmark_pointing.py --samples 2800000 --repeat 5 --json validate-out/benchmark_pointing.json

Run it at two commits for an A/B comparison of :meth:`gsc_harmonic.scan.planck.PlanckScan.pointing`:
the machine's speed drifts, so alternate the two and keep the fastest of each.

* ``pointing``: ``PlanckScan.pointing`` of the first ``--samples`` samples of the first detector into
  preallocated arrays, with and without the RING pixels (nside 128), on 1 and 2 threads, for
  32.5 Hz (phases repeat every spin), 32.51 Hz (every 5 spins), 32.5123 Hz (never) on the stepped
  axis and 32.5 Hz on the continuous axis; ns per sample, fastest of ``--repeat``.
* ``pieces``: one piece's worth of each per-sample operation on 2**14 random pointings, one thread:
  ``quaternion_to_pointing`` (numpy), ``ducc0.misc.quat2ptg`` (1 and 2 threads; another quaternion
  convention, timed only), ``ducc0.healpix`` ang2pix, and numpy's cos + sin; and
  ``ducc0.pointingprovider.PointingProvider.get_rotated_quaternions`` (1 and 2 threads) on a mission
  chunk's 2.8e6 samples: slerp between satellite quaternions and one detector rotation, the
  quaternions that ``quat2ptg`` would then convert (timed only).
"""
from __future__ import annotations

import argparse
import os
import time
from pathlib import Path

import ducc0
import numpy as np

from gsc_harmonic.io.atomic import write_json
from gsc_harmonic.scan.planck import PlanckScan
from gsc_harmonic.scan.quaternions import pointing_to_quaternion, quaternion_to_pointing

CASES = (("32.5 Hz stepped (repeat every spin)", 32.5, "stepped"),
         ("32.51 Hz stepped (repeat every 5 spins)", 32.51, "stepped"),
         ("32.5123 Hz stepped (never repeat)", 32.5123, "stepped"),
         ("32.5 Hz continuous axis", 32.5, "continuous"))


def fastest(fn, repeat: int) -> float:
    """Seconds of the fastest of ``repeat`` calls of ``fn``."""
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t0)
    return best


def pointing_cases(n: int, repeat: int, nside: int) -> dict:
    """ns per sample of PlanckScan.pointing per case, threads and with/without pixels."""
    out = {}
    ptg, pix = np.empty((n, 3)), np.empty(n, dtype=np.int64)
    for name, rate, motion in CASES:
        scan = PlanckScan(sample_rate=rate, axis_motion=motion)
        det = scan.detectors[0]
        row = {}
        for nt in (1, 2):
            row[f"{nt} thread(s)"] = fastest(lambda: scan.pointing(0, n, det, nthreads=nt, out=ptg), repeat) / n * 1e9
            row[f"{nt} thread(s) + pixels"] = fastest(
                lambda: scan.pointing(0, n, det, nthreads=nt, out=ptg, pixel_nside=nside, pixel_out=pix), repeat) / n * 1e9
        out[name] = row
    return out


def pieces(repeat: int, nside: int, seed: int = 1) -> dict:
    """ns per sample of the per-sample operations on one piece (2**14 samples), one thread unless stated."""
    n = 1 << 14
    rng = np.random.default_rng(seed)
    ptg = np.column_stack([np.arccos(rng.uniform(-1, 1, n)), rng.uniform(0, 2 * np.pi, n), rng.uniform(-np.pi, np.pi, n)])
    q = pointing_to_quaternion(ptg)
    w, x, y, z = (np.ascontiguousarray(q[:, i]) for i in range(4))
    xyzw = np.ascontiguousarray(q[:, [1, 2, 3, 0]])
    out, pix = np.empty((n, 3)), np.empty(n, dtype=np.int64)
    hb = ducc0.healpix.Healpix_Base(nside, "RING")
    half = 0.5 * ptg[:, 1]
    calls = 200

    def per_sample(fn) -> float:
        return fastest(lambda: [fn() for _ in range(calls)], repeat) / (calls * n) * 1e9

    # ducc0's PointingProvider: satellite quaternions (x, y, z, w) at 1 Hz, slerped to the samples and
    # rotated by one detector quaternion; timed on 2.8e6 samples (a mission chunk), as a mission would call it
    big = 2_800_000
    sat = rng.normal(size=(4096, 4))
    sat /= np.linalg.norm(sat, axis=1)[:, None]
    det = np.array([0.1, 0.2, 0.3, 0.9]) / np.linalg.norm([0.1, 0.2, 0.3, 0.9])
    quats = np.empty((big, 4))
    providers = {nt: ducc0.pointingprovider.PointingProvider(0.0, 1.0, sat, nthreads=nt) for nt in (1, 2)}

    def provider(nt: int) -> float:
        return fastest(lambda: providers[nt].get_rotated_quaternions(0.0, 32.5, det, out=quats), repeat) / big * 1e9

    return {"quaternion_to_pointing (numpy)": per_sample(lambda: quaternion_to_pointing(w, x, y, z, out=out)),
            "ducc0 PointingProvider.get_rotated_quaternions, 1 thread": provider(1),
            "ducc0 PointingProvider.get_rotated_quaternions, 2 threads": provider(2),
            "ducc0.misc.quat2ptg, 1 thread": per_sample(lambda: ducc0.misc.quat2ptg(xyzw, nthreads=1, out=out)),
            "ducc0.misc.quat2ptg, 2 threads": per_sample(lambda: ducc0.misc.quat2ptg(xyzw, nthreads=2, out=out)),
            f"ducc0.healpix ang2pix (nside {nside})": per_sample(lambda: hb.ang2pix(ptg[:, :2], out=pix)),
            "numpy cos + sin": per_sample(lambda: (np.cos(half), np.sin(half)))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=2_800_000, help="samples per pointing call (a mission chunk)")
    ap.add_argument("--repeat", type=int, default=5, help="timings are the fastest of this many")
    ap.add_argument("--nside", type=int, default=128)
    ap.add_argument("--label", default="")
    ap.add_argument("--json", type=Path, default=Path("validate-out/benchmark_pointing.json"))
    args = ap.parse_args()
    res = {"benchmark": "pointing", "label": args.label, "samples": args.samples, "repeat": args.repeat,
           "cores": os.cpu_count(), "ducc0": ducc0.__version__, "loadavg_start": os.getloadavg(),
           "pointing_ns_per_sample": pointing_cases(args.samples, args.repeat, args.nside),
           "pieces_ns_per_sample": pieces(args.repeat, args.nside), "loadavg_end": os.getloadavg()}
    for name, row in res["pointing_ns_per_sample"].items():
        print(f"{name:<42}" + "  ".join(f"{k}: {v:5.1f}" for k, v in row.items()))
    for name, v in res["pieces_ns_per_sample"].items():
        print(f"{name:<58}{v:6.1f} ns/sample")
    args.json.parent.mkdir(parents=True, exist_ok=True)
    write_json(args.json, res)
    print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
