"""Command line: ``gsc-harmonic run | show-config | pattern | plan | compare``.  The only place logging is configured."""
from __future__ import annotations

import argparse
import logging
import os
import sys
import time
from dataclasses import replace
from pathlib import Path
from typing import Sequence

import numpy as np

from ._version import __version__
from .beams.composite import PiecewisePattern
from .beams.reference import REFERENCE_TARGETS
from .beams.reference_files import check_reference_edges, read_reference_patterns, write_reference_grasp
from .beams.reference_response import reference_properties
from .beams.regions import integrated_fractions, integrated_stokes_fractions, split_regions
from .config import apply_overrides, config_to_toml, load_config
from .io.run_dir import (OutputDirInUseError, ResumeRefusedError, abandon_run_dir, prepare_output_dir,
                         prepare_run_dir, run_status)
from .io.run_manifest import finish_run, read_manifest, run_identity
from .pipeline.comparison_run import run_comparison
from .pipeline.mission import run_mission
from .pipeline.mission.run import mission_identity
from .pipeline.paper_run import simulate
from .pipeline.run_outputs import write_run
from .planner import check_run_memory, plan_command

EPILOG = """\
examples:
  gsc-harmonic run --out paper-run                     # the paper's case (alpha = 80 deg, 180 x 180 samples)
  gsc-harmonic run my.toml --out run2 --set scan.alpha_deg=90 --engine direct
  gsc-harmonic show-config --set beam.edges_deg=[1.5,6.0]
  gsc-harmonic pattern --out reference-pattern         # the reference pattern's GRASP files
"""


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="gsc-harmonic",
        description="Galaxy straylight contamination through every region of a radiometer's antenna pattern "
                    "(Burigana et al. 2001), by harmonic total convolution (ducc0) or a direct pixel sum.",
        epilog=EPILOG, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--version", action="version", version=f"gsc-harmonic {__version__}")
    verbosity = p.add_mutually_exclusive_group()
    verbosity.add_argument("-v", "--verbose", action="count", default=0,
                           help="more log output (-v: info, -vv: debug); errors then show a traceback")
    verbosity.add_argument("-q", "--quiet", action="store_true", help="only errors; no progress bars")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")

    def add_config_args(sp: argparse.ArgumentParser) -> None:
        sp.add_argument("config", nargs="?", default=None, metavar="CONFIG",
                        help="TOML configuration file (default: the paper's case, alpha = 80 deg)")
        sp.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                        help="override one configuration key, value in TOML syntax (repeatable), "
                             "e.g. --set scan.alpha_deg=90 --set engine.lmax=[255,255,127]")

    run = sub.add_parser("run", help="simulate the time-ordered data and write the products",
                         description="Simulate G_r for every region and write config.toml, tod.h5, maps.fits, "
                                     "summary.json and figures/ into --out.")
    add_config_args(run)
    run.add_argument("--out", required=False, default=None, metavar="DIR",
                     help="output directory (refused if it exists and is not empty, unless --overwrite); "
                          "default: output.directory of the configuration. DIR/run.json says whether the "
                          "run in DIR is complete (docs/file_formats.md, \"Run directory\")")
    run.add_argument("--engine", choices=["harmonic", "direct"], default=None,
                     help="convolution engine (default: engine.kind of the configuration, 'harmonic')")
    again = run.add_mutually_exclusive_group()
    again.add_argument("--overwrite", action="store_true",
                       help="replace a previous run in --out: its files are removed first (refused if DIR holds "
                            "other files)")
    run.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    again.add_argument("--resume", action="store_true",
                       help="scan.preset = \"planck\" only: continue the interrupted mission in --out from its "
                            "last completed chunk (refused unless DIR/run.json is a mission's of the same "
                            "configuration and input files; the maps and data then equal an uninterrupted run's)")

    show = sub.add_parser("show-config", help="print the resolved configuration as TOML")
    add_config_args(show)

    pat = sub.add_parser("pattern", help="write the reference pattern's GRASP files and print its response table")
    pat.add_argument("--out", required=True, metavar="DIR",
                     help="directory for main.grd, intermediate.cut, far.cut (refused if it exists and is not "
                          "empty, unless --overwrite)")
    pat.add_argument("--edges-deg", type=float, nargs="+", default=[1.2, 5.0], metavar="DEG",
                     help="the two region edges main|intermediate and intermediate|far for the "
                          "integrated-response table, strictly increasing (default 1.2 5.0)")
    pat.add_argument("--overwrite", action="store_true", help="replace the files of an existing output directory")
    cmp_ = sub.add_parser("compare", help="GSC against other systematics: beam distortion, 1/f noise, CMB, "
                                          "foregrounds (paper Sect. 5, Figs. 9-12)",
                          description="Run the GSC case, the elliptical main-beam distortion, the 1/f-noise "
                                      "destriping run and the reference spectra; write Figs. 9-12 and a table of "
                                      "delta T_l per multipole bin into --out.")
    cmp_.add_argument("--out", required=True, metavar="DIR", help="output directory")
    cmp_.add_argument("--paper-resolution", action="store_true",
                      help="the paper's 5-arcmin beam-distortion case (18.7 M samples, ~1-2 min) instead of 10'")
    plan = sub.add_parser("plan", help="predict memory, time and accuracy per region; choose lmax/kmax",
                          description="Print the cost and accuracy plan for CONFIG (memory of each region's "
                                      "interpolator, set-up and interpolation time from measured rates, predicted "
                                      "error), the cheapest per-region (lmax, kmax) meeting --target, and the "
                                      "run's predicted peak memory counting every array it allocates (pointing, "
                                      "streams, maps, interpolators: the estimate 'gsc-harmonic run' checks). "
                                      "Exits 1, with the reason, if the run would not fit in memory.")
    add_config_args(plan)
    plan.add_argument("--target", type=float, default=1e-3,
                      help="accuracy target, fraction of each region's peak |G| (default 1e-3)")
    plan.add_argument("--memory-limit-gib", type=float, default=None,
                      help="memory the whole run may use, GiB (default: 90 %% of the machine's available "
                           "memory, as 'gsc-harmonic run' checks)")
    return p


def _setup_logging(verbose: int, quiet: bool) -> None:
    level = logging.ERROR if quiet else (logging.WARNING if verbose == 0 else
                                         logging.INFO if verbose == 1 else logging.DEBUG)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s", "%H:%M:%S"))
    pkg = logging.getLogger("gsc_harmonic")
    pkg.handlers[:] = [handler]
    pkg.setLevel(level)
    pkg.propagate = False
    logging.getLogger("healpy").setLevel(logging.WARNING if verbose < 2 else logging.DEBUG)


def _load(args):
    cfg = load_config(args.config)
    if args.overrides:
        cfg = apply_overrides(cfg, args.overrides)
    return cfg


def _cmd_run(args) -> int:
    cfg = _load(args)
    out = args.out or cfg.output.directory
    if not out:
        raise ValueError("no output directory: give --out DIR (or output.directory in the configuration)")
    if args.engine and args.engine != cfg.engine.kind:  # config.toml and run.json record the engine used
        cfg = replace(cfg, engine=replace(cfg.engine, kind=args.engine))
    if cfg.scan.preset == "planck":
        return _run_mission(args, cfg, out)
    if args.resume:
        raise ValueError("--resume applies to scan.preset = \"planck\" missions only; a paper run cannot be "
                         "continued: run it again (--overwrite replaces it)")
    _check_memory(cfg)
    comm = _mpi_comm()
    t0 = time.perf_counter()
    existed = _existing_state(out)
    _prepare_out(out, run_identity(cfg), "paper", args.overwrite or cfg.output.overwrite, comm)
    try:
        products = simulate(cfg, progress=not args.quiet, comm=comm)
        if products is None:  # an MPI rank other than 0: rank 0 writes the products
            return 0
        write_run(out, cfg, products, figures=cfg.output.figures and not args.no_figures)
    except KeyboardInterrupt:
        _abandon(out, existed, comm)
        print(f"gsc-harmonic: interrupted; {_left_as(out, 'run it again with --overwrite')}", file=sys.stderr)
        return 130
    except Exception:  # refused input (a zero pattern, a bad sky file ...): no directory of a run that never began
        _abandon(out, existed, comm)
        raise
    if not args.quiet:
        regs = products.signals
        print(f"wrote {out}/ ({products.engine} engine, {products.pixel.size} samples, "
              f"{time.perf_counter() - t0:.1f} s)")
        for name, g in regs.items():
            print(f"  {name:>14s}: G in [{g.min() * 1e6:10.4f}, {g.max() * 1e6:10.4f}] uK, "
                  f"fraction of int J {products.fractions[name]:.4%}")
    return 0


def _existing_state(out: str) -> str:
    """``"missing"``, ``"empty"`` or ``"used"``: what ``out`` was before this run prepared it."""
    p = Path(out)
    if not p.is_dir():
        return "missing"
    return "used" if any(p.iterdir()) else "empty"


def _abandon(out: str, before: str, comm) -> None:
    """Rank 0 undoes the preparation of a run that wrote nothing into a directory that was missing or empty
    (a directory an ``--overwrite`` emptied stays marked incomplete)."""
    if before != "used" and (comm is None or comm.Get_rank() == 0):
        abandon_run_dir(out, existed=before == "empty")


def _left_as(out: str, then: str) -> str:
    """What an interrupted run left in ``out`` (its run.json says), for the interrupt message."""
    if run_status(out) == "incomplete":
        return f"{out} is marked incomplete (run.json status \"incomplete\"): {then}"
    return f"nothing in {out} was changed"


def _prepare_out(out: str, identity: dict, kind: str, overwrite: bool, comm, *, resume: bool = False,
                 hint: str = "or pass --overwrite") -> None:
    """Rank 0 prepares the output directory and marks it incomplete (``prepare_run_dir``, docs/file_formats.md,
    "Run directory"); every rank raises the same error, a non-empty directory's with ``hint``, if it may not be used."""
    error: Exception | None = None
    if comm is None or comm.Get_rank() == 0:
        try:
            prepare_run_dir(out, kind=kind, identity=identity, overwrite=overwrite, resume=resume)
        except OutputDirInUseError as exc:
            error = OutputDirInUseError(f"{exc} ({hint})")
        except ResumeRefusedError as exc:
            error = ResumeRefusedError(f"{exc}: choose another --out or pass --overwrite to start it again")
        except (OSError, ValueError) as exc:  # --out is a file, foreign files under --overwrite, ...
            error = exc
    if comm is not None:
        message = comm.bcast(None if error is None else str(error), root=0)
        if error is None and message is not None:
            error = FileExistsError(message)
    if error is not None:
        raise error


def _run_mission(args, cfg, out: str) -> int:
    """A full mission (scan.preset = "planck"): streamed chunk by chunk, resumable."""
    if cfg.engine.kind != "harmonic":
        raise ValueError("scan.preset = \"planck\" runs use the harmonic engine only (the direct sum of "
                         "~1e9 samples is not affordable)")
    _check_memory(cfg)
    comm = _mpi_comm()  # chunks split over the ranks; rank 0 writes every file
    rank = 0 if comm is None else comm.Get_rank()
    t0 = time.perf_counter()
    existed = _existing_state(out)
    _prepare_out(out, mission_identity(cfg), "mission", args.overwrite or cfg.output.overwrite, comm,
                 resume=args.resume, hint="or pass --overwrite, or --resume to continue it")
    try:
        res = run_mission(cfg, out, resume=args.resume, progress=not args.quiet and rank == 0, comm=comm)
    except Exception:  # refused input before the first chunk: no directory of a mission that never began
        _abandon(out, existed, comm)
        raise
    except KeyboardInterrupt as exc:  # Ctrl-C or SIGTERM, at a chunk boundary: 128 + the signal's number
        _abandon(out, existed, comm)
        then = "its completed chunks are kept: rerun with --resume to continue"
        if rank == 0:  # under MPI every rank stops; rank 0, which writes the files, says what is left
            print(f"gsc-harmonic: interrupted; {_left_as(out, then)}", file=sys.stderr)
        return int(getattr(exc, "exit_status", 130))
    if res is None:  # an MPI worker
        return 0
    if not args.quiet:
        print(f"wrote {out}/ (mission, {res.samples} samples, {res.layout}, {time.perf_counter() - t0:.1f} s)")
    return 0


def _mpi_comm():
    """MPI_COMM_WORLD when running under mpirun with more than one rank (mpi4py installed), else None."""
    if not any(k in os.environ for k in ("PMI_RANK", "OMPI_COMM_WORLD_RANK", "PMIX_RANK", "PMI_SIZE")):
        return None
    try:
        from mpi4py import MPI
    except ImportError:
        return None
    comm = MPI.COMM_WORLD
    return comm if comm.Get_size() > 1 else None


def _check_memory(cfg) -> None:
    """Refuse a run whose predicted peak memory exceeds 90 % of the available memory.

    Every array the run allocates is counted (:func:`gsc_harmonic.planner.memory.run_memory`: pointing,
    streams, maps, the pattern quadrature, the sky, the interpolators), the same estimate
    ``gsc-harmonic plan`` prints; the one-line error names the largest parts and the keys behind them.
    """
    check_run_memory(cfg, engine=cfg.engine.kind)


def _cmd_show_config(args) -> int:
    sys.stdout.write(config_to_toml(_load(args)))
    return 0


def _cmd_pattern(args) -> int:
    edges_deg = check_reference_edges(args.edges_deg, what="--edges-deg")  # before anything is written
    out = Path(args.out)
    try:
        prepare_output_dir(out, overwrite=args.overwrite)
    except FileExistsError as exc:
        if not out.is_dir():
            raise
        raise FileExistsError(f"output directory {out} exists and is not empty; choose another one or pass "
                              f"--overwrite to replace its main.grd, intermediate.cut, far.cut") from exc
    paths = write_reference_grasp(out)
    pats = read_reference_patterns(paths)
    edges = np.radians(edges_deg)
    regions = split_regions([pats["main"], pats["intermediate"], pats["far"]], edges=edges)
    fr = integrated_fractions(regions)
    print(f"wrote {', '.join(str(p) for p in paths.values())}")
    print("\nintegrated response of the files read back (fraction of the whole pattern):")
    bounds = [0.0, *edges_deg, 180.0]
    for (name, f), lo, hi in zip(fr.items(), bounds[:-1], bounds[1:]):
        print(f"  {name:>14s}  {lo:6.2f} - {hi:6.2f} deg  {f:9.4%}")
    print("\npolarized fractions of the files read back (the region's integrals of Q, U, |P|, V over its I; "
          "Q, U on the local basis; cx/co = integral |cx|^2 / integral |co|^2, x co-polar Ludwig-3):")
    for name, pf in integrated_stokes_fractions(regions).items():
        print(f"  {name:>14s}  Q/I {pf['Q']:+8.4f}  U/I {pf['U']:+8.4f}  |P|/I {pf['P']:7.4f}  V/I {pf['V']:+8.4f}  "
              f"cx/co {pf['cross_to_co']:7.4f}")
    whole = PiecewisePattern([pats["main"], pats["intermediate"], pats["far"]], edges, name="reference (files)")
    props = reference_properties(whole)
    print("\nreference targets (paper Sects. 2.2-2.3), measured on the files read back:")
    for key, tgt in REFERENCE_TARGETS.items():
        want = (f"{tgt['value']} +- {tgt['tol']}" if "value" in tgt else
                f"in {tgt['range']}" if "range" in tgt else f"<= {tgt['max']}")
        print(f"  {key:>24s}  {float(props[key]):12.6g}   target {want} {tgt.get('unit', '')}")
    return 0


def _cmd_compare(args) -> int:
    prepare_run_dir(args.out, kind="compare", identity={"paper_resolution": bool(args.paper_resolution)})
    manifest = read_manifest(args.out)
    result = run_comparison(args.out, paper_resolution=args.paper_resolution, progress=not args.quiet)
    finish_run(args.out, manifest, result["paths"].values())
    if not args.quiet:
        print(f"wrote {args.out}/ (comparison.md, comparison.json, figures/)")
        print(Path(args.out, "comparison.md").read_text() if Path(args.out, "comparison.md").exists() else result)
    return 0


def _cmd_plan(args) -> int:
    limit = None if args.memory_limit_gib is None else int(args.memory_limit_gib * 2**30)
    return plan_command(_load(args), target=args.target, memory_limit_bytes=limit)


def _error_line(exc: BaseException, args) -> str:
    """One line for an exception that escaped a command (the traceback is shown with -v only).

    A ValueError, KeyError or OSError the package raised (ConfigError, GraspFormatError,
    FileExistsError, ...) names its file or key itself and is printed as it is; a MemoryError
    (numpy's included) adds the hint to run ``gsc-harmonic plan``; anything else (a ducc0
    RuntimeError, an h5py OSError, a library's ValueError, ...) gets its type and the command,
    configuration and output directory it happened in.  Line breaks are folded.
    """
    msg = str(exc).strip()
    if "Assertion failure" in msg:  # ducc0: "<file>: <line> (<function>):\n\nAssertion failure\n<what>"
        msg = "ducc0 assertion failure: " + msg.split("Assertion failure", 1)[1].strip()
    msg = " ".join(part.strip() for part in msg.splitlines() if part.strip()) or type(exc).__name__
    if isinstance(exc, MemoryError):
        return (f"out of memory: {msg}; 'gsc-harmonic plan' with the same configuration and --set options "
                f"shows what the run needs")
    tb = exc.__traceback__
    while tb is not None and tb.tb_next is not None:
        tb = tb.tb_next
    raised_here = tb is not None and str(tb.tb_frame.f_globals.get("__name__", "")).startswith("gsc_harmonic")
    if raised_here and isinstance(exc, (ValueError, KeyError, OSError)):
        return msg
    config = getattr(args, "config", None)
    where = [f"'gsc-harmonic {args.command}'", f"configuration {config}" if config else "the default configuration"]
    if getattr(args, "out", None):
        where.append(f"output {args.out}")
    return f"{type(exc).__name__}: {msg} (in {', '.join(where)}; -v shows the traceback)"


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gsc-harmonic`` console script; returns the exit code."""
    parser = _parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 2
    _setup_logging(args.verbose, args.quiet)
    handlers = {"run": _cmd_run, "show-config": _cmd_show_config, "pattern": _cmd_pattern, "plan": _cmd_plan,
                "compare": _cmd_compare}
    try:
        return handlers[args.command](args)
    except KeyboardInterrupt:  # run handles its own; here compare, pattern, plan, show-config
        out = getattr(args, "out", None)
        left = f"; {_left_as(out, 'run it again with --overwrite')}" if out and run_status(out) == "incomplete" else ""
        print(f"gsc-harmonic: interrupted{left}", file=sys.stderr)
        return 130
    except Exception as exc:  # ConfigError, GraspFormatError, FileExistsError, MemoryError, ducc0, h5py, ...
        if args.verbose:
            raise
        print(f"gsc-harmonic: error: {_error_line(exc, args)}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
