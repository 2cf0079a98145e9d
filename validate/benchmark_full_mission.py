"""Benchmark: the whole 30 GHz mission (4 years, four radiometers, ring sets) and its MPI strong scaling.

Numbers are measured here, printed and saved as JSON; nothing is asserted.  Every run is
the real ``gsc-harmonic run`` command (default configuration, ``scan.preset = "planck"``:
the four LFI 30 GHz radiometers, ring sets, the configuration's lmax / kmax) in a fresh
process tree, so the numbers include the interpreter, the pattern, the sky, the
interpolators' set-up and the products.

    python validate/benchmark_full_mission.py                        # both parts, 4 years
    python validate/benchmark_full_mission.py --years 0.25 --mpi-years 0.25 --repeats 2
    python validate/benchmark_full_mission.py --only full --tod maps  # the 4 years, maps only
    python validate/benchmark_full_mission.py --only mpi --mpi-years 1 --json mpi.json

Parts (``--only`` picks some):

* ``full``: the mission of ``--years`` (default 4: 1.64e10 samples per region over the four
  radiometers), once per ``--tod`` mode: ``maps`` (``mission.write_tod = false``) and
  ``tod`` (the default: the ring-set TOD written, float64).  Wall time, peak resident set
  (the largest process's ``ru_maxrss`` from ``os.wait4``, and every process's VmHWM), and
  "flat memory": a thread reads VmRSS of the run's processes every ``--poll`` seconds and
  the run's debug log (``-vv``) gives the time of each committed chunk, so the resident set
  is reported after the first chunks, at 25/50/75/100 % of the chunks, and at its peak.
  Targets: <= 5 min, memory flat (``flat``: the resident set at the last chunk within
  FLAT_TOLERANCE of the one after the first chunks).
* ``mpi``: the mission of ``--mpi-years`` (default 1) in three layouts of ranks x threads,
  interleaved, ``--repeats`` times each (fastest kept): ``1x2`` (serial, engine.nthreads = 2),
  ``2x1`` (``mpiexec -n 2``, engine.nthreads = 1 per rank) and ``1x1`` (serial, one
  thread); ``--layouts`` picks others (e.g. ``1x1 1x16 2x8 4x4`` on a cluster node).  On the 2-core development machine ``1x2`` and ``2x1`` hold the same two cores,
  the honest comparison there; ``1x1`` is the one-core reference of the classic
  strong-scaling efficiency T(1 rank) / (2 T(2 ranks)).  Reported: wall-time and stream-time
  (``summary.json`` ``timings_s.total_s``, rank 0's ``stream_mission``) efficiencies, peak
  memory per rank, and whether the MPI products equal the serial ones: ``mission.h5``
  (every dataset and attribute) and ``maps.fits`` (every column) with ``numpy.array_equal``
  through ``validate/compare_run_outputs.py``, ``summary.json`` without its timings and
  ``mpi_ranks``.  The thread count is part of a mission's identity (docs/mission.md, MPI):
  the bit-for-bit comparison is with the serial run of the same engine.nthreads (``1x1``);
  the comparison with ``1x2`` is reported too (ducc0 differs in the last bits between
  thread counts).

Each run records the sha256 of the package's sources it ran (``code_sha256``): runs of different
code are reported as not comparable.  Where others edit the working tree meanwhile, run a frozen copy:
``cp -r src /tmp/frozen && PYTHONPATH=/tmp/frozen python validate/benchmark_full_mission.py``.

Outputs go under ``--tmp`` (default a fresh directory in /tmp), deleted afterwards unless
``--keep``.  ``--set`` adds overrides to every run (e.g. ``--set 'engine.lmax=[291,263,139]'``).
"""
from __future__ import annotations

import argparse
import hashlib
import importlib.util
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from compare_run_outputs import VOLATILE_SUMMARY_KEYS, compare_fits, compare_h5

YEAR_DAYS = 365.25
#: the whole mission, years
FULL_YEARS = 4.0
GIB = 2.0 ** 30
#: the resident set at the last chunk may exceed the one after the first chunks by this fraction and be "flat"
FLAT_TOLERANCE = 0.05
_CHUNK = re.compile(r"chunk (\d+)/(\d+) committed")


def code_fingerprint() -> str:
    """sha256 of the imported package's sources (paths and contents): a run's code.

    Several people may edit the working tree while a benchmark runs; two runs compared bit for bit
    must have run the same code (run from a copy: ``PYTHONPATH=/copy/src``).
    """
    spec = importlib.util.find_spec("gsc_harmonic")
    root = Path(next(iter(spec.submodule_search_locations)))
    h = hashlib.sha256()
    for path in sorted(root.rglob("*.py")):
        h.update(str(path.relative_to(root)).encode() + b"\0" + path.read_bytes())
    return h.hexdigest()


def _launcher() -> str:
    """mpiexec / mpirun on PATH, else beside the interpreter (mpich from PyPI in the venv)."""
    path = os.pathsep.join([os.environ.get("PATH", ""), str(Path(sys.executable).parent)])
    for name in ("mpiexec", "mpirun"):
        found = shutil.which(name, path=path)
        if found:
            return found
    raise FileNotFoundError("no mpiexec/mpirun on PATH nor beside the interpreter (pip install mpi4py mpich)")


def _children() -> dict[int, list[int]]:
    """ppid -> pids of every process in /proc."""
    kids: dict[int, list[int]] = {}
    for entry in os.scandir("/proc"):
        if not entry.name.isdigit():
            continue
        try:
            with open(f"/proc/{entry.name}/stat") as fh:
                ppid = int(fh.read().rsplit(")", 1)[1].split()[1])
        except (OSError, IndexError, ValueError):
            continue
        kids.setdefault(ppid, []).append(int(entry.name))
    return kids


def _status(pid: int) -> dict[str, int]:
    """VmRSS and VmHWM of ``pid``, bytes (empty once it is gone)."""
    out = {}
    try:
        with open(f"/proc/{pid}/status") as fh:
            for line in fh:
                if line.startswith(("VmRSS:", "VmHWM:")):
                    out[line[:5]] = int(line.split()[1]) * 1024
    except OSError:
        pass
    return out


def _rank(pid: int) -> int | None:
    """PMI_RANK of a rank started by mpiexec, 0 for a serial run, None for other processes (launcher, proxy)."""
    try:
        with open(f"/proc/{pid}/cmdline", "rb") as fh:
            if b"gsc_harmonic.cli" not in fh.read():
                return None
        with open(f"/proc/{pid}/environ", "rb") as fh:
            env = dict(kv.split(b"=", 1) for kv in fh.read().split(b"\0") if b"=" in kv)
    except OSError:
        return None
    return int(env.get(b"PMI_RANK", b"0"))


class Monitor:
    """Samples VmRSS of a process tree's ``gsc_harmonic.cli`` processes every ``period`` s; reads its log."""

    def __init__(self, proc: subprocess.Popen, period: float, t0: float):
        self.proc, self.period, self.t0 = proc, period, t0
        self.samples: list[tuple[float, dict[int, int]]] = []  # (t, rank -> VmRSS)
        self.hwm: dict[int, int] = {}  # rank -> last VmHWM seen
        self.commits: list[tuple[float, int, int]] = []  # (t, chunks done, n_chunks)
        self.log_tail: list[str] = []
        self._ranks: dict[int, int | None] = {}  # pid -> rank of the run's processes
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=self._poll, daemon=True),
                         threading.Thread(target=self._read, daemon=True)]
        for t in self._threads:
            t.start()

    def _poll(self) -> None:
        while not self._stop.is_set():
            kids, todo, rss = _children(), [self.proc.pid], {}
            while todo:
                pid = todo.pop()
                todo += kids.get(pid, [])
                rank = self._ranks.get(pid)
                if rank is None:  # not cached while None: a forked child may not have exec'd yet
                    rank = self._ranks[pid] = _rank(pid)
                if rank is not None:
                    st = _status(pid)
                    if st:
                        rss[rank] = st["VmRSS"]
                        self.hwm[rank] = max(self.hwm.get(rank, 0), st["VmHWM"])
            if rss:
                self.samples.append((time.perf_counter() - self.t0, rss))
            self._stop.wait(self.period)

    def _read(self) -> None:
        for line in self.proc.stderr:
            m = _CHUNK.search(line)
            if m:
                self.commits.append((time.perf_counter() - self.t0, int(m.group(1)), int(m.group(2))))
            elif "DEBUG" not in line:
                self.log_tail = (self.log_tail + [line.rstrip()])[-40:]

    def stop(self) -> None:
        self._stop.set()
        for t in self._threads:
            t.join(timeout=10)


def _rss_at(mon: Monitor, t: float, rank: int = 0) -> float | None:
    """Rank ``rank``'s VmRSS (GiB) in the last sample at or before ``t`` seconds (the first one after if none)."""
    before = [rss[rank] for ts, rss in mon.samples if rank in rss and ts <= t]
    after = [rss[rank] for ts, rss in mon.samples if rank in rss and ts > t][:1]
    vals = before[-1:] or after
    return vals[0] / GIB if vals else None


def _thin(items: list, n: int = 1500) -> list:
    """At most about ``n`` evenly spaced items of ``items`` (the last one kept)."""
    step = max(1, len(items) // n)
    return items[::step] + ([items[-1]] if items and (len(items) - 1) % step else [])


def memory_profile(mon: Monitor) -> dict:
    """Rank 0's resident set after the first chunks, at 25/50/75/100 % of them, and at its peak (GiB)."""
    if not mon.commits:
        return {"note": "no committed chunk seen in the log"}
    n = mon.commits[-1][2]
    when = {c: t for t, c, _ in mon.commits}
    first = max(2, n // 100) if n >= 2 else 1
    marks = {"after_first_chunks": first, "at_25pc": max(1, n // 4), "at_50pc": max(1, n // 2),
             "at_75pc": max(1, 3 * n // 4), "at_last_chunk": n}
    out: dict = {"chunks": n, "first_chunks": first}
    for key, c in marks.items():  # after chunk c: while chunk c + 1 is computed (the sample before its commit)
        out[f"rss_{key}_gib"] = _rss_at(mon, when.get(min(c + 1, n), mon.commits[-1][0]))
    stream = [rss[0] for ts, rss in mon.samples if 0 in rss and when.get(first, 0.0) <= ts <= mon.commits[-1][0]]
    out["rss_peak_while_streaming_gib"] = max(stream) / GIB if stream else None
    out["vmhwm_rank0_gib"] = mon.hwm.get(0, 0) / GIB
    a, b = out["rss_after_first_chunks_gib"], out["rss_at_last_chunk_gib"]
    if a and b:
        out["growth_first_to_last_gib"] = b - a
        out["growth_peak_over_first_gib"] = (out["rss_peak_while_streaming_gib"] or b) - a
        out["flat"] = bool(b - a <= FLAT_TOLERANCE * a)
        out["flat_criterion"] = f"rss at the last chunk <= (1 + {FLAT_TOLERANCE}) x rss after the first chunks"
    out["series_t_s_rss_gib"] = _thin([(round(ts, 2), round(rss[0] / GIB, 4)) for ts, rss in mon.samples if 0 in rss])
    out["commits_t_s_chunk"] = _thin([(round(t, 2), c) for t, c, _ in mon.commits], 300)
    return out


def run_cli(out: Path, overrides: list[str], *, ranks: int, nthreads: int, poll: float) -> dict:
    """``[mpiexec -n ranks] python -m gsc_harmonic.cli -vv run --out out`` with ``overrides``: times and memory."""
    cmd = [sys.executable, "-m", "gsc_harmonic.cli", "-vv", "run", "--out", str(out), "--no-figures", "--overwrite"]
    for item in [*overrides, f"engine.nthreads={nthreads}"]:
        cmd += ["--set", item]
    if ranks > 1:
        cmd = [_launcher(), "-n", str(ranks), *cmd]
    env = dict(os.environ, TQDM_DISABLE="1")
    if nthreads > 0:  # numpy's BLAS threads: no more than the engine's
        env["OMP_NUM_THREADS"] = str(nthreads)
    load0, code = os.getloadavg(), code_fingerprint()
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True, env=env)
    mon = Monitor(proc, poll, t0)
    _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    mon.stop()
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode}:\n" + "\n".join(mon.log_tail))
    if code_fingerprint() != code:
        code = "changed during the run"
    summary = json.loads((out / "summary.json").read_text())
    size = sum(p.stat().st_size for p in out.iterdir() if p.is_file())
    timings = summary.get("timings_s", {})
    return {"ranks": ranks, "nthreads": nthreads, "wall_s": wall, "loadavg_before": load0,
            "loadavg_after": os.getloadavg(), "samples": summary.get("n_samples"), "layout": summary.get("layout"),
            "chunks": summary.get("chunks"), "mpi_ranks": summary.get("mpi_ranks"), "output_bytes": size,
            "stream_s": timings.get("total_s"), "engine_setup_s": timings.get("engine_setup_s"),
            "pattern_sky_s": timings.get("pattern_sky_s"),
            "stages_s": {k: timings.get(k) for k in ("pointing_s", "interpol_s", "maps_s", "write_s", "commit_s",
                                                     "wait_s")},
            "max_rss_gib_wait4": usage.ru_maxrss * 1024 / GIB,
            "vmhwm_gib_per_rank": {r: v / GIB for r, v in sorted(mon.hwm.items())},
            "memory": memory_profile(mon), "command": " ".join(cmd), "code_sha256": code}


def predicted_memory(overrides: list[str], nthreads: int) -> dict:
    """The planner's predicted peak of one rank (``gsc-harmonic plan``'s run memory), GiB above the interpreter."""
    from gsc_harmonic.config import RunConfig, apply_overrides
    from gsc_harmonic.planner.memory import run_memory

    cfg = apply_overrides(RunConfig(), [*overrides, f"engine.nthreads={nthreads}"])
    est = run_memory(cfg, engine="harmonic")
    return {"peak_gib": est.total / GIB, "stage": est.stage}


def compare_products(a: Path, b: Path, codes: tuple[str, str]) -> dict:
    """mission.h5 (datasets, attributes), maps.fits (columns), summary.json (no timings, mpi_ranks): a vs b.

    ``codes``: the two runs' :func:`code_fingerprint`; a comparison of runs of different code says so.
    """
    same_code = codes[0] == codes[1] and "changed" not in codes[0]
    diffs = [] if same_code else [f"NOT COMPARABLE: the runs ran different code ({codes[0][:12]} vs {codes[1][:12]})"]
    diffs += compare_h5(a / "mission.h5", b / "mission.h5") + compare_fits(a / "maps.fits", b / "maps.fits")
    strip = VOLATILE_SUMMARY_KEYS | {"mpi_ranks"}

    def clean(obj: object) -> object:
        if isinstance(obj, dict):
            return {k: clean(v) for k, v in obj.items() if k not in strip}
        return [clean(v) for v in obj] if isinstance(obj, list) else obj

    sa, sb = (clean(json.loads((p / "summary.json").read_text())) for p in (a, b))
    if sa != sb:
        diffs.append("summary.json differs (timings and mpi_ranks excluded)")
    return {"identical": not diffs, "same_code": same_code, "n_differences": len(diffs), "differences": diffs[:40]}


def _mission(years: float, tod: str, extra: list[str]) -> list[str]:
    return ['scan.preset="planck"', f"scan.mission_days={years * YEAR_DAYS!r}",
            f"mission.write_tod={'true' if tod == 'tod' else 'false'}", *extra]


def part_full(args: argparse.Namespace, tmp: Path, report: dict, save) -> None:
    report["full"] = {}
    for tod in args.tod:
        over = _mission(args.years, tod, args.set)
        r = run_cli(tmp / f"full_{tod}", over, ranks=1, nthreads=args.threads, poll=args.poll)
        r["predicted"] = predicted_memory(over, args.threads)
        if args.years != FULL_YEARS:
            r["EXTRAPOLATED_4yr_wall_s"] = r["wall_s"] + r["stream_s"] * (FULL_YEARS / args.years - 1)
            r["extrapolation_note"] = (f"measured {args.years} years; the stream time scaled to {FULL_YEARS} years, "
                                       "the rest (start, set-up for the shorter mission's npoints, products) once")
        report["full"][tod] = r
        save()
        m = r["memory"]
        print(f"[full, {args.years} yr, {'ring-set TOD written' if tod == 'tod' else 'maps only'}, "
              f"{args.threads} threads] wall {r['wall_s']:.1f} s (set-up {r['engine_setup_s']:.1f} s, stream "
              f"{r['stream_s']:.1f} s), {r['samples']:.4g} samples, {r['chunks']} chunks, peak RSS "
              f"{r['max_rss_gib_wait4']:.2f} GiB (predicted {r['predicted']['peak_gib']:.2f} GiB + interpreter); "
              f"RSS after {m.get('first_chunks')} chunks {m.get('rss_after_first_chunks_gib') or 0:.3f}, at the last "
              f"{m.get('rss_at_last_chunk_gib') or 0:.3f} GiB (flat: {m.get('flat')}); output "
              f"{r['output_bytes'] / GIB:.2f} GiB" + (f"; EXTRAPOLATED to {FULL_YEARS} years: "
                                                     f"{r['EXTRAPOLATED_4yr_wall_s']:.0f} s" if args.years != FULL_YEARS
                                                     else ""), flush=True)
        if not args.keep:
            shutil.rmtree(tmp / f"full_{tod}", ignore_errors=True)


def _layout(text: str) -> tuple[int, int]:
    """``"RxT"`` -> (ranks, threads per rank)."""
    try:
        ranks, threads = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"--layouts: {text!r} is not RANKSxTHREADS (e.g. 2x1)") from None
    if ranks < 1 or threads < 1:
        raise argparse.ArgumentTypeError(f"--layouts: {text!r} needs at least one rank and one thread")
    return ranks, threads


def scaling(best: dict[str, dict[str, float]]) -> dict:
    """Speed-ups and efficiencies of the fastest times ``best`` (layout -> wall_s, stream_s).

    Against ``1x1`` (one core): speed-up T(1x1) / T(L) and efficiency speed-up / cores; against the serial
    run on the same cores ``1x(R*T)``: T(1x(R*T)) / T(L) (1 = as fast as threads alone).
    """
    out: dict = {}
    for name in best:
        r, t = _layout(name)
        row: dict = {"cores": r * t}
        for key in ("wall_s", "stream_s"):
            if "1x1" in best:
                row[f"speedup_vs_1x1_{key}"] = best["1x1"][key] / best[name][key]
                row[f"efficiency_vs_1x1_{key}"] = row[f"speedup_vs_1x1_{key}"] / (r * t)
            same = f"1x{r * t}"
            if r > 1 and same in best:
                row[f"vs_{same}_same_cores_{key}"] = best[same][key] / best[name][key]
        out[name] = row
    return out


def part_mpi(args: argparse.Namespace, tmp: Path, report: dict, save) -> None:
    over = _mission(args.mpi_years, "tod", args.set)
    layouts = {f"{r}x{t}": (r, t) for r, t in args.layouts}
    res: dict = {"years": args.mpi_years, "repeats": args.repeats, "runs": {k: [] for k in layouts},
                 "predicted_per_rank": {k: predicted_memory(over, nt) for k, (_, nt) in layouts.items()}}
    report["mpi"] = res
    for rep in range(args.repeats):  # interleaved: the machine's load drifts
        for name, (ranks, nt) in layouts.items():
            out = tmp / f"mpi_{name}_{rep}"
            r = run_cli(out, over, ranks=ranks, nthreads=nt, poll=args.poll)
            for key in ("series_t_s_rss_gib", "commits_t_s_chunk"):
                r["memory"].pop(key, None)
            res["runs"][name].append(r)
            save()
            print(f"[mpi {name}, {args.mpi_years} yr, repeat {rep + 1}] wall {r['wall_s']:.1f} s, stream "
                  f"{r['stream_s']:.1f} s, ranks recorded {r['mpi_ranks']}, VmHWM per rank "
                  f"{', '.join(f'{v:.2f}' for v in r['vmhwm_gib_per_rank'].values())} GiB, load "
                  f"{r['loadavg_before'][0]:.1f}", flush=True)
            if rep > 0 and not args.keep:
                shutil.rmtree(out, ignore_errors=True)
    best = {k: {"wall_s": min(r["wall_s"] for r in v), "stream_s": min(r["stream_s"] for r in v)}
            for k, v in res["runs"].items()}
    res["fastest"], res["scaling"] = best, scaling(best)
    res["products"] = {}
    for name, (ranks, nt) in layouts.items():  # every MPI run against the serial runs of its threads / cores
        for ref in {f"1x{nt}", f"1x{ranks * nt}"} & set(layouts) if ranks > 1 else ():
            codes = (res["runs"][name][0]["code_sha256"], res["runs"][ref][0]["code_sha256"])
            res["products"][f"{name}_vs_{ref}"] = compare_products(tmp / f"mpi_{name}_0", tmp / f"mpi_{ref}_0", codes)
    save()
    print(f"[mpi, fastest of {args.repeats}] " + "; ".join(
        f"{k}: wall {v['wall_s']:.1f} s, stream {v['stream_s']:.1f} s" for k, v in best.items()), flush=True)
    for name, row in res["scaling"].items():
        print(f"  {name}: " + ", ".join(f"{k} {v:.2f}" for k, v in row.items() if k != "cores"), flush=True)
    for key, c in res["products"].items():
        verdict = "identical" if c["identical"] else f"{c['n_differences']} differences, e.g. {c['differences'][:3]}"
        print(f"  products {key}: {verdict}", flush=True)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", nargs="+", default=["full", "mpi"], choices=["full", "mpi"])
    ap.add_argument("--years", type=float, default=FULL_YEARS, help="length of the 'full' runs (years of 365.25 days)")
    ap.add_argument("--tod", nargs="+", default=["maps", "tod"], choices=["maps", "tod"],
                    help="'full' runs: maps only, and/or the ring-set TOD written (the default configuration)")
    ap.add_argument("--threads", type=int, default=0, help="engine.nthreads of the 'full' runs (0: all cores)")
    ap.add_argument("--mpi-years", type=float, default=1.0, help="length of the 'mpi' runs (years)")
    ap.add_argument("--repeats", type=int, default=2, help="interleaved repeats of each 'mpi' layout (fastest kept)")
    ap.add_argument("--layouts", nargs="+", type=_layout, default=[(1, 2), (2, 1), (1, 1)], metavar="RxT",
                    help="'mpi' runs: ranks x threads per rank (default 1x2 2x1 1x1; on a cluster node e.g. "
                         "1x1 1x16 2x8 4x4 16x1)")
    ap.add_argument("--poll", type=float, default=0.5, help="seconds between two VmRSS samples")
    ap.add_argument("--set", action="append", default=[], metavar="SECTION.KEY=VALUE",
                    help="an override added to every run")
    ap.add_argument("--tmp", type=Path, default=None, help="output disk (default: a new directory in /tmp)")
    ap.add_argument("--keep", action="store_true", help="keep the run directories")
    ap.add_argument("--json", type=Path, default=Path("validate-out/benchmark_full_mission.json"))
    args = ap.parse_args(argv)

    tmp = args.tmp or Path(tempfile.mkdtemp(prefix="gsc_full_mission_", dir="/tmp"))
    tmp.mkdir(parents=True, exist_ok=True)
    import ducc0

    report: dict = {"machine": {"cpus": os.cpu_count(), "ducc0": ducc0.__version__, "loadavg_start": os.getloadavg(),
                                "date": time.strftime("%Y-%m-%d %H:%M")},
                    "package": str(Path(next(iter(importlib.util.find_spec("gsc_harmonic").submodule_search_locations)))),
                    "args": {k: str(v) for k, v in vars(args).items()}}
    args.json.parent.mkdir(parents=True, exist_ok=True)

    def save() -> None:  # after every run, so that an interrupted benchmark keeps what it measured
        report["machine"]["loadavg_now"] = os.getloadavg()
        args.json.write_text(json.dumps(report, indent=2, default=float) + "\n")

    try:
        if "full" in args.only:
            part_full(args, tmp, report, save)
        if "mpi" in args.only:
            part_mpi(args, tmp, report, save)
    finally:
        save()
        print(f"wrote {args.json}")
        if not args.keep and args.tmp is None:
            shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
