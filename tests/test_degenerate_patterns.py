"""Degenerate antenna patterns and pattern-command inputs are refused (or warned about) with one clear line.

The expected numbers are independent of the code under test: fractions of analytic patterns by a
trapezoid rule on a fine theta grid (numpy), hand-computed node values, and the thresholds stated
in beams/regions.py (NEGLIGIBLE_FRACTION), beams/gridded.py (UV_OUTSIDE_REL) and docs/file_formats.md.
"""
from __future__ import annotations

import dataclasses
import logging
from pathlib import Path

import numpy as np
import pytest

# cli.main in this process, the package logger restored after each call
from cli_runs import run_main as cli_main
from test_grasp import TWO_CUTS, UV_GRD

from gsc_harmonic import cli
from gsc_harmonic.beams.analytic import GaussianPattern
from gsc_harmonic.beams.base import Pattern
from gsc_harmonic.beams.grasp import (
    Cut,
    CutFile,
    GraspFormatError,
    GrdFile,
    GrdSet,
    read_cut,
    read_grd,
    write_cut,
    write_grd,
)
from gsc_harmonic.beams.gridded import (
    UV_OUTSIDE_REL,
    CutPattern,
    UVGridPattern,
    pattern_from_grasp,
)
from gsc_harmonic.beams.reference import ReferencePattern
from gsc_harmonic.beams.reference_files import REFERENCE_FILES, write_reference_grasp
from gsc_harmonic.beams.regions import (
    NEGLIGIBLE_FRACTION,
    integrated_fractions,
    pattern_norm,
    region_integrals,
    split_regions,
)
from gsc_harmonic.config import BeamConfig
from gsc_harmonic.pipeline.paper_run import build_regions

D = np.radians
SMALL_RUN = ["--set", "scan.n_spin=6", "--set", "scan.n_samples=6", "--set", "engine.lmax=[15,15,15]",
             "--set", "engine.kmax=[4,4,4]", "--no-figures"]


@pytest.fixture(scope="module")
def reference_dir(tmp_path_factory) -> Path:
    """The reference pattern's three GRASP files (written once for the module)."""
    d = tmp_path_factory.mktemp("reference")
    write_reference_grasp(d)
    return d


def _scaled_grd(src: Path, dst: Path, factor: float) -> Path:
    """``src`` with every field multiplied by ``factor`` (power by factor^2)."""
    g = read_grd(src)
    sets = [dataclasses.replace(s, field=s.field * factor) for s in g.sets]
    return write_grd(dst, GrdFile(path=None, header=g.header, ktype=g.ktype, icomp=g.icomp, ncomp=g.ncomp,
                                  igrid=g.igrid, sets=sets))


def _scaled_cut(src: Path, dst: Path, factor: float) -> Path:
    return write_cut(dst, [dataclasses.replace(c, field=c.field * factor) for c in read_cut(src).cuts])


def _one_line_error(capsys, rc: int) -> str:
    err = capsys.readouterr().err.strip()
    assert rc == 2 and "Traceback" not in err and len(err.splitlines()) == 1, err
    return err


# --------------------------------------------------------------------------- the pattern command


def test_pattern_refuses_a_used_directory_unless_overwrite(tmp_path, capsys, monkeypatch):
    # the tables printed after the files are written are test_cli.py's business (and ~5 s of CPU): stubbed
    monkeypatch.setattr(cli, "integrated_stokes_fractions", lambda regions: {})
    monkeypatch.setattr(cli, "reference_properties", lambda pattern: {k: np.nan for k in cli.REFERENCE_TARGETS})
    monkeypatch.setattr(cli, "integrated_fractions", lambda regions: {r.name: np.nan for r in regions})
    out = tmp_path / "mine"
    out.mkdir()
    (out / "main.grd").write_text("the user's own main beam\n")
    err = _one_line_error(capsys, cli_main(["pattern", "--out", str(out)]))
    assert str(out) in err and "--overwrite" in err
    assert (out / "main.grd").read_text() == "the user's own main beam\n"  # untouched
    assert sorted(p.name for p in out.iterdir()) == ["main.grd"]

    assert cli_main(["pattern", "--out", str(out), "--overwrite"]) == 0
    assert isinstance(pattern_from_grasp(out / "main.grd"), UVGridPattern)  # replaced by the reference grid
    assert {p.name for p in out.iterdir()} == set(REFERENCE_FILES.values())


def test_pattern_help_lists_overwrite(capsys):
    with pytest.raises(SystemExit):
        cli_main(["pattern", "--help"])
    assert "--overwrite" in capsys.readouterr().out


@pytest.mark.parametrize("edges, expect", [
    (["5", "1"], "strictly increasing"),
    (["1.2", "1.2"], "strictly increasing"),
    (["0", "1.2"], "strictly increasing in (0, 180)"),
    (["1.2", "180"], "strictly increasing in (0, 180)"),
    (["1.2"], "exactly two region edges"),
    (["1.2", "5", "20"], "exactly two region edges"),
    (["3", "5"], "main.grd, which covers theta <= 2.00576 deg"),     # arcsin(0.035) = 2.00576 deg
    (["1.2", "12"], "intermediate.cut, which covers theta <= 10 deg"),
])
def test_pattern_checks_edges_before_writing(tmp_path, capsys, edges, expect):
    out = tmp_path / "new"
    err = _one_line_error(capsys, cli_main(["pattern", "--out", str(out), "--edges-deg", *edges]))
    assert "--edges-deg" in err and expect in err, err
    assert not out.exists()  # nothing written, not even the directory


# --------------------------------------------------------------------------- zero and negligible regions


class _Zero(Pattern):
    name = "zero model"

    def _power(self, theta, phi):
        return np.zeros(np.broadcast(theta, phi).shape)


def test_all_zero_model_is_refused_not_divided_by_zero():
    regions = split_regions(_Zero())
    for fn in (integrated_fractions, pattern_norm, region_integrals):
        with pytest.raises(ValueError, match=r"whole pattern's integral of J is 0 .*'main'.*'far'"):
            fn(regions)


def test_zero_main_beam_file_is_refused_naming_file_and_region(reference_dir, tmp_path):
    zero = _scaled_grd(reference_dir / "main.grd", tmp_path / "zero_main.grd", 0.0)
    beam = BeamConfig(main=str(zero))
    with pytest.raises(ValueError) as info:
        build_regions(beam, pattern_dir=tmp_path / "ref")
    msg = str(info.value)
    assert str(zero) in msg and "region 'main'" in msg and "integral of J is 0" in msg, msg


def test_all_three_zero_files_are_one_line_error_in_a_run(reference_dir, tmp_path, capsys):
    files = {}
    for region, name in REFERENCE_FILES.items():
        scale = _scaled_grd if name.endswith(".grd") else _scaled_cut
        files[region] = scale(reference_dir / name, tmp_path / f"zero_{name}", 0.0)
    args = ["-q", "run", "--out", str(tmp_path / "run")]
    args += [a for r, p in files.items() for a in ("--set", f"beam.{r}='{p}'")]
    err = _one_line_error(capsys, cli_main(args + SMALL_RUN))
    assert "whole pattern's integral of J is 0" in err and str(files["main"]) in err, err
    assert "ZeroDivisionError" not in err


@pytest.mark.parametrize("power_scale, refused", [(1e-8, True), (1e-6, False)])
def test_negligible_region_threshold(reference_dir, tmp_path, power_scale, refused):
    """A main-beam file with its power scaled by s: with the unscaled files' fractions a = 0.983817 (main)
    and b = 0.016183 (the rest; test_cli.py pins them to the reference targets), the main fraction is
    f = a s / (a s + b): s = 1e-8 gives 6.08e-7 < NEGLIGIBLE_FRACTION = 1e-6 (refused), s = 1e-6 gives
    6.08e-5 (accepted, and f is that number)."""
    scaled = _scaled_grd(reference_dir / "main.grd", tmp_path / "faint_main.grd", np.sqrt(power_scale))
    beam = BeamConfig(main=str(scaled))
    expected = 0.983817 * power_scale / (0.983817 * power_scale + 0.016183)
    assert (expected < NEGLIGIBLE_FRACTION) == refused
    if refused:
        # the message's 3 digits: 6.08e-07
        with pytest.raises(ValueError, match=rf"'main' .* {expected:.3g} of the whole pattern's \(below 1e-06\)"):
            build_regions(beam, pattern_dir=tmp_path / "ref")
    else:
        fr = integrated_fractions(build_regions(beam, pattern_dir=tmp_path / "ref"))
        # a, b are rounded to 1e-6: f is known to 1e-6 / b = 6e-5 relative
        assert fr["main"] == pytest.approx(expected, rel=1e-4)


def test_analytic_model_with_empty_far_region_is_accepted():
    """A Gaussian (FWHM 33') has no far sidelobes: its far fraction, exp(-4 ln 2 (5 deg / 33')^2) ~ 1e-100,
    is the right answer, not a wrong input."""
    fr = integrated_fractions(split_regions(GaussianPattern(D(33.0 / 60.0))))
    assert fr["far"] < 1e-90 and fr["main"] == pytest.approx(1.0, abs=1e-5)


# --------------------------------------------------------------------------- uv grids beyond the unit circle


def _uv_grd(tmp_path: Path, name: str, outside_power: float | None) -> Path:
    """A 25 x 25 uv grid over [-1.2, 1.2]^2 of J = exp(-(u^2 + v^2)/0.1) inside the unit circle; outside,
    J = outside_power x the peak (None: the Gaussian itself)."""
    u = np.linspace(-1.2, 1.2, 25)
    rho2 = u[None, :] ** 2 + u[:, None] ** 2
    J = np.exp(-rho2 / 0.1)
    if outside_power is not None:
        J = np.where(rho2 > 1.0, outside_power, J)
    fld = np.stack([np.sqrt(J), np.zeros_like(J)]).astype(complex)
    s = GrdSet(xs=-1.2, ys=-1.2, xe=1.2, ye=1.2, nx=25, ny=25, klimit=0, ix=0, iy=0, field=fld,
               mask=np.ones(J.shape, bool))
    return write_grd(tmp_path / name, GrdFile(path=None, header=["uv test"], ktype=1, icomp=3, ncomp=2, igrid=1,
                                              sets=[s]))


def test_uv_nodes_outside_the_unit_circle_with_power_are_refused(tmp_path):
    p = _uv_grd(tmp_path, "wide.grd", None)  # e.g. (0.8, 0.7): u^2 + v^2 = 1.13, J = exp(-11.3) = 1.2e-5
    with pytest.raises(ValueError, match=rf"{p}: \d+ uv node\(s\) outside the unit circle .*not directions"):
        pattern_from_grasp(p)
    with pytest.raises(ValueError, match=r"outside the unit circle"):  # just above the stated threshold
        pattern_from_grasp(_uv_grd(tmp_path, "faint.grd", 10 * UV_OUTSIDE_REL))


@pytest.mark.parametrize("outside_power", [0.0, 0.1 * UV_OUTSIDE_REL])
def test_uv_nodes_outside_with_zero_power_are_accepted(tmp_path, outside_power):
    pat = pattern_from_grasp(_uv_grd(tmp_path, "ok.grd", outside_power))
    # the grid reaches |u| = 1.2 > 1: it covers the forward hemisphere, theta <= 90 deg
    assert pat.theta_max == pytest.approx(np.pi / 2, abs=1e-12)
    assert pat.power(0.0, 0.0) == pytest.approx(1.0, rel=1e-12)  # node (0, 0): J = exp(0)


# --------------------------------------------------------------------------- a single cut


def _axisym(theta):
    """An azimuthally symmetric test pattern, linear in theta: bilinear interpolation is then exact."""
    return 2.0 - theta / np.pi


def test_single_cut_is_axisymmetric_with_a_warning_naming_the_file(tmp_path, caplog):
    tp = np.arange(-180.0, 180.0 + 1e-9, 0.5)
    J = _axisym(D(np.abs(tp)))
    p = write_cut(tmp_path / "one.cut", [Cut(header="one cut", v_ini=-180.0, v_inc=0.5, v_num=tp.size, c=0.0,
                                             icomp=3, icut=1, ncomp=2, field=np.stack([np.sqrt(J), 0 * J]))])
    with caplog.at_level(logging.WARNING, logger="gsc_harmonic"):
        pat = pattern_from_grasp(p)
    assert any(str(p) in r.getMessage() and "azimuthally symmetric" in r.getMessage() for r in caplog.records), \
        caplog.text
    # independent integrals of J sin theta over [0, 5] and [5, 180] deg (trapezoid, 1e-4 deg steps)
    near, far = (np.trapezoid(_axisym(t) * np.sin(t), t)
                 for t in (D(np.linspace(0.0, 5.0, 50_001)), D(np.linspace(5.0, 180.0, 1_750_001))))
    fr = integrated_fractions(split_regions(pat))
    # J linear in theta: the bilinear table and the exact-edge quadrature are exact, the trapezoid rule's
    # error is ~ (1e-4 deg)^2 relative: 1e-9
    assert fr["far"] == pytest.approx(far / (near + far), rel=1e-9)
    assert pat.power(D(30.0), D([0.0, 90.0, 200.0])) == pytest.approx(_axisym(D(30.0)), rel=1e-12)


def test_single_cut_with_unequal_sides_takes_their_mean_at_every_azimuth(tmp_path):
    # first cut of TWO_CUTS: theta' = -10, -5, 0, 5, 10 with J = 0.9^2 0.95^2 1 1.05^2 1.1^2 (co = 0.6 a, cx = 0.8 a)
    cut = read_cut(_write(tmp_path, "two.cut", TWO_CUTS)).cuts[0]
    pat = CutPattern([cut], source=tmp_path / "first.cut", name="first.cut")
    side_mean = {5.0: (1.05 ** 2 + 0.95 ** 2) / 2, 10.0: (1.1 ** 2 + 0.9 ** 2) / 2}
    for theta, want in side_mean.items():
        np.testing.assert_allclose(pat.power(D(theta), D([0.0, 45.0, 90.0, 180.0, 300.0])), want, rtol=1e-12)


def test_single_reference_cut_gives_that_plane_s_symmetric_fraction(reference_dir, tmp_path):
    """The far file cut to its phi' = 0 cut gives the far fraction of the symmetric beam with that plane's
    profile (1.74 %, not the whole pattern's 1.00 %): the fraction is right for the one cut given."""
    one = write_cut(tmp_path / "far_phi0.cut", [read_cut(reference_dir / "far.cut").cuts[0]])
    pats = [pattern_from_grasp(reference_dir / n, copol="x") for n in ("main.grd", "intermediate.cut")]
    regions = split_regions(pats + [pattern_from_grasp(one)])
    ints = region_integrals(regions)
    ref = ReferencePattern()
    th = D(np.linspace(5.0, 180.0, 35_001))
    side_mean = 0.5 * (ref.power(th, np.zeros_like(th)) + ref.power(th, np.full_like(th, np.pi)))
    far = 2 * np.pi * np.trapezoid(side_mean * np.sin(th), th)
    frac = far / (ints["main"] + ints["intermediate"] + far)
    assert frac == pytest.approx(0.0174, abs=5e-5)
    # bilinear on the file's 0.5 deg nodes against the analytic profile: 1e-3 relative
    assert ints["far"] / sum(ints.values()) == pytest.approx(frac, rel=1e-3)


# --------------------------------------------------------------------------- zero steps, coverage


def _write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


def test_zero_grid_steps_name_the_file_line_and_field(tmp_path):
    grd = _write(tmp_path, "flat.grd", UV_GRD.replace("-0.03 -0.02 0.03 0.02\n4 3 0\n1 1",
                                                      "-0.03 -0.02 -0.03 0.02\n4 3 0\n1 1", 1))
    with pytest.raises(GraspFormatError, match=rf"^{grd}: line 8: set 1: XS = XE = -0.03 with NX = 4 > 1 \(line 9\)"):
        pattern_from_grasp(grd)
    cut = _write(tmp_path, "flat.cut", TWO_CUTS.replace("-10.0 5.0 5 0.0", "-10.0 0.0 5 0.0"))
    with pytest.raises(GraspFormatError, match=rf"^{cut}: line 2: cut 1 .*V_INC = 0 with V_NUM = 5"):
        pattern_from_grasp(cut)


def test_in_memory_zero_step_names_the_pattern():
    with pytest.raises(ValueError, match=r"^my grid: the u \(x\) nodes are not strictly increasing"):
        UVGridPattern([0.0, 0.0, 0.0], [-0.1, 0.0, 0.1], np.ones((3, 3)), name="my grid")


def test_region_not_covered_by_its_file_names_file_region_and_ranges(reference_dir):
    main = pattern_from_grasp(reference_dir / "main.grd", copol="x")   # covers theta <= arcsin(0.035)
    far = pattern_from_grasp(reference_dir / "far.cut", copol="x")
    with pytest.raises(ValueError) as info:
        split_regions([main, far, far], edges=D([3.0, 5.0]))
    msg = str(info.value)
    assert msg.startswith(f"{reference_dir / 'main.grd'}: Region 'main' [0, 3] deg is not covered"), msg
    assert "covers [0, 2.00576] deg" in msg, msg


def test_cut_file_errors_keep_the_set_name(tmp_path):
    cf = read_cut(_write(tmp_path, "two.cut", TWO_CUTS))
    assert isinstance(cf, CutFile)
    with pytest.raises(ValueError, match=rf"^{tmp_path / 'x.cut'} \(dup\): cuts 0 and 1 have the same phi'"):
        CutPattern([cf.cuts[0], cf.cuts[0]], name="dup", source=tmp_path / "x.cut")
