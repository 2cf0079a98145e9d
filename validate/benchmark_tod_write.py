"""Benchmark: writing a float64 time line into a float32 HDF5 dataset, numpy's cast against HDF5's.

Numbers are measured here, printed and saved as JSON; nothing is asserted.

    python validate/benchmark_tod_write.py
    python validate/benchmark_tod_write.py --samples 2000000 --writes 5 --repeats 7

What the mission's writer does with one stream of one chunk (``io.hdf5_chunks.write_1d``):
``--writes`` consecutive slices of ``--samples`` float64 values into a chunked float32
dataset (HDF5 chunks of 2^18), for each compression.  Two ways are timed, interleaved, in
ns per sample (median and fastest of ``--repeats`` files):

* ``hdf5_cast``: ``ds[k0:k1] = values`` with the float64 array (HDF5 converts it);
* ``write_1d``: the package's writer, which casts with numpy first where HDF5 would convert
  (and compresses gzip's whole chunks on two threads, with zlib here; the mission passes an ISA-L
  level, whose deflate ``benchmark_tod_compression.py`` times).

Both files are read back and compared with numpy's cast before any timing is kept (they agree
bit for bit on normal values).  The files go to ``--tmp`` (default: the system's temporary
directory), i.e. the page cache: the disk is not what is measured.
"""
from __future__ import annotations

import argparse
import os
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import h5py
import numpy as np


def write_file(path: Path, values: np.ndarray, writes: int, compression: str, how: str, pool) -> float:
    """Seconds to create ``path`` and write ``writes`` copies of ``values`` one after the other."""
    from gsc_harmonic.io.hdf5_chunks import write_1d
    from gsc_harmonic.pipeline.mission.layout import compression as filters

    n = values.shape[0]
    t0 = time.perf_counter()
    with h5py.File(path, "w") as f:
        ds = f.create_dataset("tod", shape=(writes * n,), dtype=np.float32, chunks=(1 << 18,),
                              **filters(compression, "timeline"))
        for k in range(writes):
            if how == "hdf5_cast":
                ds[k * n:(k + 1) * n] = values
            else:
                write_1d(ds, k * n, values, pool)
    return time.perf_counter() - t0


def main() -> None:
    from gsc_harmonic.io.atomic import write_json

    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--samples", type=int, default=2_000_000)
    ap.add_argument("--writes", type=int, default=5)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--compression", nargs="+", default=["none", "gzip"], choices=["none", "gzip", "lzf"])
    ap.add_argument("--tmp", type=Path, default=None)
    ap.add_argument("--out", type=Path, default=Path("validate-out/benchmark_tod_write"))
    args = ap.parse_args()

    values = np.cumsum(np.random.default_rng(7).normal(size=args.samples)) * 1e-6  # a K-like random walk
    want = np.tile(values.astype(np.float32), args.writes)
    total = args.samples * args.writes
    report = {"samples_per_write": args.samples, "writes": args.writes, "repeats": args.repeats,
              "cpus": os.cpu_count(), "rows": []}
    with tempfile.TemporaryDirectory(dir=args.tmp) as tmp, ThreadPoolExecutor(2) as pool:
        for comp in args.compression:
            ways = ("hdf5_cast", "write_1d")
            for how in ways:  # correctness first
                path = Path(tmp) / f"{how}.h5"
                write_file(path, values, args.writes, comp, how, pool)
                with h5py.File(path, "r") as f:
                    if f["tod"][()].tobytes() != want.tobytes():
                        raise SystemExit(f"{comp}/{how}: the file differs from numpy's float32 cast")
            times: dict[str, list[float]] = {w: [] for w in ways}
            for _ in range(args.repeats):
                for how in ways:
                    path = Path(tmp) / f"{how}.h5"
                    times[how].append(write_file(path, values, args.writes, comp, how, pool) / total * 1e9)
                    path.unlink()
            for how in ways:
                row = {"compression": comp, "way": how, "ns_per_sample_median": float(np.median(times[how])),
                       "ns_per_sample_fastest": float(np.min(times[how]))}
                report["rows"].append(row)
                print(f"{comp:5s} {how:10s} {row['ns_per_sample_median']:7.2f} ns/sample median, "
                      f"{row['ns_per_sample_fastest']:7.2f} fastest")
    args.out.mkdir(parents=True, exist_ok=True)
    write_json(args.out / "benchmark_tod_write.json", report)
    print(f"wrote {args.out / 'benchmark_tod_write.json'}")


if __name__ == "__main__":
    main()
