"""Mutation audit: does the test suite fail when the code is broken on purpose?

Each entry of ``validate/mutants.json`` is one deliberate bug of the kind a real one would be (a
sign, a factor 2, a swapped angle, an off-by-one, a dropped check): a text ``old`` that occurs
exactly once in ``file``, replaced by ``new``, and the test files that should catch it.  For each
mutant this script applies it to a *copy* of ``src/`` (the working tree is never modified, so an
interrupted audit leaves nothing behind), runs those test files with ``pytest -x`` against the
copy (``PYTHONPATH``), and records the verdict it measured:

* ``killed``: a test failed (or the run errored or ran past ``--timeout``);
* ``survived``: every test passed;
* ``stale``: ``old`` no longer occurs exactly once (the code changed; the entry needs updating).

An entry's ``caught_only_by_audit_tests`` marks a mutant that the suite let through until the
audit added the test that catches it.  An entry's ``expect`` is ``killed`` or, for a mutant argued equivalent in its ``note`` (it cannot
change any output the package promises), ``survives``.  Before the mutants, the same test files
run on the unmodified copy (``--no-baseline`` skips this): a failing baseline would make every
mutant look killed, so the audit stops there.  The exit status is 1 when a mutant expected to be
killed survived or an entry is stale, else 0.  Results are printed and saved as JSON.

    python validate/mutation_audit.py --list
    python validate/mutation_audit.py --area scan            # one area (scan, convolve, maps, systematics, ...)
    python validate/mutation_audit.py --id maps:P11 scan:PL13
    python validate/mutation_audit.py --audit-tests          # those only the audit's tests catch
    python validate/mutation_audit.py                        # everything: hours on 2 cores

The catalogue was written by the mutation audits of 2026-12-16 (docs/testing.md), which also
added the tests that kill the mutants the suite had let through.
"""
from __future__ import annotations

import argparse
import json
import logging
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CATALOGUE = Path(__file__).with_name("mutants.json")
log = logging.getLogger("mutation_audit")


def load_catalogue(path: Path = CATALOGUE) -> list[dict]:
    """The mutants, each with id, file, old, new, tests, expect (killed | survives), note."""
    entries = json.loads(path.read_text())
    ids = set()
    for i, m in enumerate(entries):
        for key in ("id", "file", "old", "new", "tests", "expect"):
            if key not in m:
                raise SystemExit(f"{path}: entry {i} ({m.get('id', '?')}) has no field {key!r}")
        if m["expect"] not in ("killed", "survives"):
            raise SystemExit(f"{path}: {m['id']}: expect = {m['expect']!r}, must be 'killed' or 'survives'")
        if m["id"] in ids:
            raise SystemExit(f"{path}: id {m['id']!r} appears twice")
        ids.add(m["id"])
    return entries


def _env(src: Path) -> dict:
    env = dict(os.environ, MPLBACKEND="Agg")
    env["PYTHONPATH"] = os.pathsep.join([str(src)] + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else []))
    return env


def _pytest(tests: list[str], env: dict, timeout: float) -> tuple[int | None, str, float]:
    """(return code or None on timeout, the output's tail, seconds) of ``pytest -x`` on ``tests``."""
    cmd = [sys.executable, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", *tests]
    t0 = time.perf_counter()
    try:
        proc = subprocess.run(cmd, cwd=ROOT, env=env, capture_output=True, text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        return None, "", time.perf_counter() - t0
    return proc.returncode, (proc.stdout + proc.stderr)[-4000:], time.perf_counter() - t0


def _first_failure(output: str) -> str | None:
    m = re.search(r"^(?:FAILED|ERROR) (\S+)", output, re.M)
    return m.group(1) if m else None


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--area", nargs="+", help="only these areas (the part of an id before ':')")
    ap.add_argument("--id", nargs="+", dest="ids", help="only these mutants")
    ap.add_argument("--audit-tests", action="store_true",
                    help="only the mutants the suite let through before the audit added the tests that catch them")
    ap.add_argument("--list", action="store_true", help="list the selected mutants and stop")
    ap.add_argument("--timeout", type=float, default=900.0, help="seconds per test run (a mutant past it is killed)")
    ap.add_argument("--no-baseline", action="store_true", help="do not first run the tests on the unmodified code")
    ap.add_argument("--catalogue", type=Path, default=CATALOGUE)
    ap.add_argument("--out", type=Path, default=Path("validate-out/mutation_audit.json"))
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(message)s")

    entries = load_catalogue(args.catalogue)
    if args.area:
        entries = [m for m in entries if m["id"].split(":")[0] in set(args.area)]
    if args.audit_tests:
        entries = [m for m in entries if m.get("caught_only_by_audit_tests")]
    if args.ids:
        unknown = set(args.ids) - {m["id"] for m in entries}
        if unknown:
            raise SystemExit(f"{args.catalogue}: no mutant {sorted(unknown)} (in the selected areas)")
        entries = [m for m in entries if m["id"] in set(args.ids)]
    if not entries:
        raise SystemExit("no mutant selected")
    if args.list:
        for m in entries:
            print(f"{m['id']:24s} {m['expect']:8s} {m['file']}  ({' '.join(m['tests'])})")
        return 0

    from tqdm import tqdm

    results: list[dict] = []
    with tempfile.TemporaryDirectory(prefix="mutation_audit_") as tmp:
        src = Path(tmp) / "src"
        shutil.copytree(ROOT / "src", src, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
        env = _env(src)
        where = subprocess.run([sys.executable, "-c", "import gsc_harmonic; print(gsc_harmonic.__file__)"],
                               cwd=ROOT, env=env, capture_output=True, text=True, check=True).stdout.strip()
        if not Path(where).resolve().is_relative_to(src.resolve()):
            raise SystemExit(f"PYTHONPATH={src} does not shadow the installed package ({where}): cannot audit")
        if not args.no_baseline:
            union = sorted({t for m in entries for t in m["tests"]})
            log.info("baseline: %d test files on the unmodified code", len(union))
            rc, out, sec = _pytest(union, env, max(args.timeout, 3600.0))
            if rc != 0:
                raise SystemExit(f"baseline failed (rc {rc}, {sec:.0f} s): the audit would mean nothing\n{out}")
            log.info("baseline passed in %.0f s", sec)
        for m in tqdm(entries, desc="mutants", unit="mutant"):
            path = src / Path(m["file"]).relative_to("src")
            text = path.read_text()
            row = {k: m[k] for k in ("id", "file", "expect", "tests")}
            if text.count(m["old"]) != 1:
                row.update(verdict="stale", occurrences=text.count(m["old"]))
            else:
                path.write_text(text.replace(m["old"], m["new"]))
                try:
                    rc, out, sec = _pytest(m["tests"], env, args.timeout)
                finally:
                    path.write_text(text)
                verdict = "survived" if rc == 0 else "killed"
                row.update(verdict=verdict, rc=rc, seconds=round(sec, 1),
                           timeout=rc is None, caught_by=None if rc in (0, None) else _first_failure(out))
            results.append(row)
            log.info("%-24s %-8s (expected %s)%s", row["id"], row["verdict"], m["expect"],
                     f" by {row['caught_by']}" if row.get("caught_by") else "")

    bad = [r for r in results if r["verdict"] == "stale" or (r["verdict"] == "survived" and r["expect"] == "killed")]
    summary = {
        "mutants": len(results),
        "killed": sum(r["verdict"] == "killed" for r in results),
        "survived": sum(r["verdict"] == "survived" for r in results),
        "survived_as_expected": sum(r["verdict"] == "survived" and r["expect"] == "survives" for r in results),
        "stale": sum(r["verdict"] == "stale" for r in results),
        "unexpected": [r["id"] for r in bad],
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    tmp_out = args.out.with_suffix(".json.tmp")
    tmp_out.write_text(json.dumps({"summary": summary, "results": results}, indent=1))
    os.replace(tmp_out, args.out)
    print(json.dumps(summary, indent=1))
    print(f"wrote {args.out}")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
