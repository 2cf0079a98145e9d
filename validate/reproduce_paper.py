"""Reproduce Burigana et al. (2001): our numbers beside the paper's (docs/reproduction.md) and Sect. 2.3's estimates.

Runs the paper's case at alpha = 80 deg and 90 deg with the harmonic engine,
prints the comparison table (agree / differs per statement, and why) and the
simple estimates of Sect. 2.3 from our pattern fractions and the levels measured
on our sky map (gsc_harmonic.analysis.reproduction.estimate_inputs), and writes
them as markdown and JSON into --out.

    python validate/reproduce_paper.py --out validate-out/reproduce
"""
from __future__ import annotations

import argparse
import logging
from dataclasses import asdict
from pathlib import Path

from gsc_harmonic.analysis.reproduction import (
    estimate_inputs,
    format_rows,
    paper_comparison,
    simple_estimates,
)
from gsc_harmonic.beams.reference import SPILLOVER_2A_WINDOW, ReferencePattern
from gsc_harmonic.beams.reference_response import integrate_window
from gsc_harmonic.config import apply_overrides, load_config
from gsc_harmonic.io.atomic import write_json, write_text
from gsc_harmonic.pipeline.paper_run import build_sky, simulate
from gsc_harmonic.sky.galaxy import galaxy_statistics


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--set", dest="overrides", action="append", default=[], help="section.key=value")
    ap.add_argument("--out", type=Path, default=Path("validate-out/reproduce"))
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    cfg = load_config(None)
    if args.overrides:
        cfg = apply_overrides(cfg, args.overrides)
    p80 = simulate(apply_overrides(cfg, ["scan.alpha_deg=80.0"]))
    p90 = simulate(apply_overrides(cfg, ["scan.alpha_deg=90.0"]))
    rows = paper_comparison(p80, p90)
    sky = build_sky(cfg.sky)
    stats = galaxy_statistics(sky)
    fr = dict(p80.fractions)
    if cfg.beam.pattern == "reference":
        ref = ReferencePattern()
        fr["2a"] = integrate_window(ref, *SPILLOVER_2A_WINDOW) / p80.norm
    inputs = estimate_inputs(sky)
    est = simple_estimates(fr, inputs, p80.signals)
    text = ("## Our runs vs the paper (alpha = 80 deg; alpha = 90 deg in the last row)\n\n" + format_rows(rows)
            + "\n\n## Simple estimates of Sect. 2.3 from our pattern fractions and measured sky levels\n\n"
            + format_rows(est) + "\n")
    print(text)
    args.out.mkdir(parents=True, exist_ok=True)
    write_text(args.out / "reproduction.md", text)
    write_json(args.out / "reproduction.json", {"comparison": [asdict(r) for r in rows],
                                                "estimates": [asdict(r) for r in est],
                                                "sky_statistics": stats, "estimate_inputs": inputs, "fractions": fr})
    print(f"wrote {args.out}/reproduction.md and .json")


if __name__ == "__main__":
    main()
