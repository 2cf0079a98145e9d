"""Measured peak memory of ``gsc-harmonic run`` against the planner's prediction (``planner.memory.run_memory``).

Each case runs the real command in a fresh Python process: after the imports the
resident-set high-water mark is reset (Linux ``/proc/self/clear_refs``; elsewhere the
``ru_maxrss`` after the imports is the baseline), then ``gsc_harmonic.cli.main(["run",
...])`` runs and the peak resident set above that baseline is reported next to the
prediction for the same configuration.  Every case is run at two sizes.

Usage::

    python validate/measure_run_memory.py            # every case (a few minutes, < 2 GB each)
    python validate/measure_run_memory.py --quick    # one size of two cases
    python validate/measure_run_memory.py --json out.json
    python validate/measure_run_memory.py --case "mission, one pass"

Exits 1 if a prediction is outside ``[measured / FACTOR, measured x FACTOR]`` (FACTOR = 1.5).
"""
from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile

FACTOR = 1.5
SMALL = ["engine.lmax=[63,63,31]", "engine.kmax=[4,4,4]", "sky.nside=32", "output.figures=false"]
POL2 = ['scan.detector_names=["a","b"]', "scan.detector_psi_pol_deg=[0.0,45.0]", 'sky.source="galaxy30_pol"']
GAUSS = ['beam.pattern="gaussian"']
PLANCK = ['scan.preset="planck"', *SMALL, *GAUSS]
#: name -> the two sizes' overrides
CASES: dict[str, list[list[str]]] = {
    "paper, default config": [[], ["scan.n_spin=1000", "scan.n_samples=1000"]],
    "paper, lmax 63": [["scan.n_spin=1000", "scan.n_samples=1000", *SMALL],
                       ["scan.n_spin=2000", "scan.n_samples=2000", *SMALL]],
    "paper, gaussian beam": [["scan.n_spin=1000", "scan.n_samples=1000", *GAUSS, *SMALL],
                             ["scan.n_spin=2500", "scan.n_samples=2000", *GAUSS, *SMALL]],
    "paper, 2 detectors, polarized": [["scan.n_spin=500", "scan.n_samples=1000", *SMALL, *POL2],
                                      ["scan.n_spin=1500", "scan.n_samples=1000", *SMALL, *POL2]],
    "mission, ring sets": [[*PLANCK, "scan.mission_days=30", "mission.chunk_periods=360"],
                           [*PLANCK, "scan.mission_days=60", "mission.chunk_periods=720"]],
    "mission, time line": [[*PLANCK, "scan.mission_days=1", "mission.chunk_periods=12",
                            "mission.ring_set_reuse=false"],
                           [*PLANCK, "scan.mission_days=2", "mission.chunk_periods=24",
                            "mission.ring_set_reuse=false"]],
    # maps only, phases that never repeat: the one-pass bin stage (lanes of sums at output.nside, no time line)
    "mission, one pass": [[*PLANCK, "scan.mission_days=2", "scan.sample_rate_hz=32.5123", "mission.write_tod=false",
                           "output.nside=64"],
                          [*PLANCK, "scan.mission_days=2", "scan.sample_rate_hz=32.5123", "mission.write_tod=false",
                           "output.nside=256"]],
}
QUICK = {"paper, lmax 63": CASES["paper, lmax 63"][:1], "mission, time line": CASES["mission, time line"][:1]}

_CHILD = r"""
import json, resource, sys
def status(key):
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith(key):
                    return int(line.split()[1]) * 1024
    except OSError:
        return None
from gsc_harmonic import cli
try:
    with open("/proc/self/clear_refs", "w") as fh:
        fh.write("5")
    base = status("VmRSS")
except OSError:
    base = None
if base is None:
    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
rc = cli.main(json.loads(sys.argv[1]))
peak = status("VmHWM") or resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
print(json.dumps({"rc": rc, "base": base, "peak": peak}))
"""


def measure(overrides: list[str]) -> dict:
    """Peak resident set above the import baseline of ``gsc-harmonic -q run`` with ``overrides``, bytes."""
    with tempfile.TemporaryDirectory(prefix="gsc_mem_") as tmp:
        argv = ["-q", "run", "--out", os.path.join(tmp, "run")]
        for o in overrides:
            argv += ["--set", o]
        proc = subprocess.run([sys.executable, "-c", _CHILD, json.dumps(argv)], capture_output=True, text=True,
                              check=False)
    if proc.returncode != 0:
        raise RuntimeError(f"run with {overrides} failed:\n{proc.stderr[-2000:]}")
    res = json.loads(proc.stdout.strip().splitlines()[-1])
    if res["rc"] != 0:
        raise RuntimeError(f"run with {overrides} exited {res['rc']}:\n{proc.stderr[-2000:]}")
    return {"measured": res["peak"] - res["base"], "baseline": res["base"]}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="one size of two cases")
    ap.add_argument("--json", metavar="FILE", help="write the table as JSON")
    ap.add_argument("--case", nargs="+", metavar="NAME", help="only these cases (names as printed)")
    args = ap.parse_args(argv)
    from gsc_harmonic.config import apply_overrides, load_config
    from gsc_harmonic.planner.memory import run_memory

    rows, bad = [], 0
    cases = QUICK if args.quick else CASES
    if args.case:
        unknown = sorted(set(args.case) - set(CASES))
        if unknown:
            ap.error(f"--case: no case {unknown}; the cases are {sorted(CASES)}")
        cases = {k: CASES[k] for k in args.case}
    for name, sizes in cases.items():
        for overrides in sizes:
            cfg = apply_overrides(load_config(None), overrides)
            est = run_memory(cfg)
            got = measure(overrides)
            ratio = est.total / got["measured"]
            ok = 1.0 / FACTOR <= ratio <= FACTOR
            bad += not ok
            rows.append({"case": name, "overrides": overrides, "stage": est.stage, "predicted": est.total,
                         "measured": got["measured"], "ratio": ratio, "ok": ok,
                         "stages": est.stages, "baseline": got["baseline"]})
            size = " ".join(o for o in overrides
                            if o.startswith(("scan.n_", "scan.mission", "mission.chunk", "output.nside")))
            print(f"{name:32s} {size or 'default size':58s} predicted {est.total / 2**20:8.1f} MiB "
                  f"({est.stage:18s}) measured {got['measured'] / 2**20:8.1f} MiB  ratio {ratio:5.2f}"
                  f"{'' if ok else '  <-- outside the factor'}", flush=True)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)
    print(f"{len(rows) - bad} of {len(rows)} within a factor {FACTOR}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
