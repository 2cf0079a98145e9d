"""Benchmark: deflating the mission's own time lines, zlib (level 1) against ISA-L (levels 0-3).

Numbers are measured here, printed and saved as JSON; nothing is asserted.

    python validate/benchmark_tod_compression.py
    python validate/benchmark_tod_compression.py --chunks 8 --repeats 5

For each case of ``benchmark_mission.py``'s ratio (the planck preset's first detector, three
regions at the planner's lmax / kmax, epsilon 1e-5): 32.5 Hz (phases repeat every spin), 32.51 Hz
(every 5 spins), 32.5123 Hz (never) on the stepped axis, and 32.5 Hz on the continuous axis.  The
engine interpolates ``--chunks`` HDF5 chunks of the time line (the mission file's chunk: one
period where periods hold whole samples, else 2^17 samples), each region's float32 values are
byte-shuffled as the HDF5 shuffle filter does, and every encoder deflates each chunk on one thread.
Reported per case, region and encoder: ns per sample (fastest of ``--repeats``), the compression
ratio (raw / stored bytes), and which ISA-L level the mission's writer picks for that case
(``pipeline.mission.writer.tod_isal_level``).  Every stream is decompressed with zlib and compared
with its input before any timing is kept.
"""
from __future__ import annotations

import argparse
import sys
import time
import zlib
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import benchmark_mission as bm  # noqa: E402  (the ratio's configuration and planner settings)

CASES = [("32.5", "stepped"), ("32.51", "stepped"), ("32.5123", "stepped"), ("32.5", "continuous")]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--chunks", type=int, default=8, help="HDF5 chunks of time line per case")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", type=Path, default=Path("validate-out/benchmark_tod_compression"))
    args = ap.parse_args()

    from isal import isal_zlib

    from gsc_harmonic.config import MissionConfig, apply_overrides
    from gsc_harmonic.convolve.harmonic import HarmonicEngine
    from gsc_harmonic.io.atomic import write_json
    from gsc_harmonic.pipeline.mission.chunking import ChunkPlan
    from gsc_harmonic.pipeline.mission.layout import _hdf5_chunks
    from gsc_harmonic.pipeline.mission.writer import tod_isal_level
    from gsc_harmonic.pipeline.paper_run import build_regions, build_sky, harmonic_settings
    from gsc_harmonic.scan.from_config import scan_from_config

    encoders = {"zlib_1": lambda b: zlib.compress(b, 1)}
    encoders.update({f"isal_{lv}": (lambda b, lv=lv: isal_zlib.compress(b, lv)) for lv in range(4)})
    bm.SETTINGS.update(bm.planner_settings())
    report = {"started": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()), "chunks": args.chunks,
              "repeats": args.repeats, "settings": dict(bm.SETTINGS), "cases": []}
    for rate, motion in CASES:
        cfg = apply_overrides(bm._cfg(1.0, reuse=False, tod="float32"),
                              [f"scan.sample_rate_hz={rate}", f"scan.axis_motion={motion!r}"])
        scan = scan_from_config(cfg.scan)
        engine = HarmonicEngine(build_sky(cfg.sky), build_regions(cfg.beam), harmonic_settings(cfg), npoints=10**8)
        plan = ChunkPlan.from_scan(scan, MissionConfig(ring_set_reuse=False), 32, polarized=False,
                                   lmax=max(s.lmax for s in engine.settings))
        size = int(_hdf5_chunks(plan, scan)[0])
        n = size * args.chunks
        sig = engine.convolve_pointing(scan.pointing(0, n, scan.detectors[0], nthreads=0), check=False)
        case = {"sample_rate_hz": float(rate), "axis_motion": motion, "chunk_samples": size,
                "mission_isal_level": tod_isal_level(plan), "regions": {}}
        for region, g in sig.items():
            raw = g.astype(np.float32)
            blocks = [np.ascontiguousarray(raw[i * size:(i + 1) * size].view(np.uint8).reshape(-1, 4).T).tobytes()
                      for i in range(args.chunks)]
            rows = {}
            for name, enc in encoders.items():
                best, stored = np.inf, None
                for _ in range(args.repeats):
                    t0 = time.perf_counter()
                    out = [enc(b) for b in blocks]
                    best = min(best, time.perf_counter() - t0)
                    stored = out
                if any(zlib.decompress(c) != b for c, b in zip(stored, blocks)):
                    raise RuntimeError(f"{name} did not round-trip ({rate} Hz {motion}, {region})")
                rows[name] = {"ns_per_sample": best / n * 1e9,
                              "ratio": sum(map(len, blocks)) / sum(map(len, stored))}
            case["regions"][region] = rows
            print(f"{rate} Hz {motion:10s} {region:12s} " + "; ".join(
                f"{k} {v['ns_per_sample']:.1f} ns x{v['ratio']:.1f}" for k, v in rows.items()), flush=True)
        print(f"  the mission's writer uses ISA-L level {case['mission_isal_level']} here", flush=True)
        report["cases"].append(case)
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "benchmark_tod_compression.json"
    write_json(path, report)
    print(f"wrote {path}")


if __name__ == "__main__":
    main()
