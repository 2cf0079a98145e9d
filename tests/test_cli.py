"""Command line ``gsc-harmonic run | show-config | pattern`` (the output contract of README.md and docs/file_formats.md).

Runs are tiny (see ``cli_runs.SMALL_SETTINGS``).  Error paths go through the
installed console script in a subprocess, so that "no traceback" means what a
user sees; successful runs call ``cli.main`` in-process to save start-up time.
"""
from __future__ import annotations

import re
import shutil
from pathlib import Path

import h5py
import numpy as np
import pytest

import gsc_harmonic
from gsc_harmonic.beams.gridded import CutPattern, UVGridPattern, pattern_from_grasp
from gsc_harmonic.config import RunConfig, apply_overrides, load_config

from cli_runs import (
    PRODUCT_FILES,
    SMALL_SETTINGS,
    run_main,
    run_script,
    set_args,
    shared_run,
    temporaries,
    tree_digest,
)


@pytest.fixture(scope="module")
def run_dir(tmp_path_factory) -> Path:
    return shared_run(tmp_path_factory)


# ------------------------------------------------------------------ version and help
def test_version():
    from importlib.metadata import version

    res = run_script(["--version"])
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip() == f"gsc-harmonic {gsc_harmonic.__version__}"
    assert gsc_harmonic.__version__ == version("gsc_harmonic")


# Options every help page must document (hard-coded: the user-facing contract).
HELP_OPTIONS = {
    (): ["--version", "-v", "--verbose", "-q", "--quiet", "run", "show-config", "pattern"],
    ("run",): ["CONFIG", "--set", "--out", "--engine", "harmonic", "direct", "--overwrite", "--no-figures"],
    ("show-config",): ["CONFIG", "--set"],
    ("pattern",): ["--out", "--edges-deg"],
}


@pytest.mark.parametrize("command", list(HELP_OPTIONS), ids=lambda c: " ".join(c) or "main")
def test_help_lists_each_option(command):
    res = run_script([*command, "--help"])
    assert res.returncode == 0, res.stderr
    text = res.stdout
    missing = [opt for opt in HELP_OPTIONS[command] if not re.search(rf"(?<![\w-]){re.escape(opt)}(?![\w-])", text)]
    assert not missing, f"help of {' '.join(command) or 'gsc-harmonic'} lacks {missing}:\n{text}"


def test_no_command_prints_help_and_fails():
    res = run_script([])
    assert res.returncode != 0
    assert "run" in res.stdout and "show-config" in res.stdout and "pattern" in res.stdout


# ------------------------------------------------------------------ run
def test_run_writes_exactly_the_products(run_dir):
    top = {p.name for p in run_dir.iterdir()}
    assert top == PRODUCT_FILES | {"figures", "run.json"}
    for name in PRODUCT_FILES:
        assert (run_dir / name).is_file() and (run_dir / name).stat().st_size > 0
    figs = list((run_dir / "figures").iterdir())
    assert figs, "figures/ is empty"
    assert not {p.name for p in figs} & {"pol_maps.png", "pol_spectra.png"}, "an intensity run has no Q/U figures"
    for p in figs:
        assert p.is_file() and p.suffix == ".png", p
        data = p.read_bytes()
        assert data.startswith(b"\x89PNG\r\n\x1a\n") and data.endswith(b"IEND\xaeB`\x82"), p
    assert not temporaries(run_dir)
    # config.toml is the fully resolved configuration of the overrides given
    assert load_config(run_dir / "config.toml") == apply_overrides(RunConfig(), list(SMALL_SETTINGS))


def test_second_run_into_non_empty_dir_is_refused(run_dir):
    before = tree_digest(run_dir)
    res = run_script(["run", "--out", str(run_dir), *set_args()])
    assert res.returncode != 0
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert lines[0].startswith("gsc-harmonic: error:")
    assert str(run_dir) in lines[0] and "--overwrite" in lines[0]
    assert tree_digest(run_dir) == before, "a refused run changed the first run's files"


def test_overwrite_replaces_the_products(run_dir, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(run_dir, out)
    before = tree_digest(out)
    # A different configuration (Gaussian beam), so that replaced files differ.
    rc = run_main(["-q", "run", "--out", str(out), "--overwrite", "--no-figures", *set_args(),
                   "--set", "beam.pattern=gaussian"])
    assert rc == 0
    after = tree_digest(out)
    # the old run's figures are removed with its other files: no figure of another run stays behind
    assert set(after) == {n for n in before if not n.startswith("figures")}
    for name in PRODUCT_FILES | {"run.json"}:
        assert after[name] != before[name], f"{name} was not replaced"
    assert load_config(out / "config.toml").beam.pattern == "gaussian"
    with h5py.File(out / "tod.h5", "r") as f:
        assert 'pattern = "gaussian"' in f.attrs["config"]
    assert not temporaries(out)


def test_bad_set_key_names_it_and_suggests(tmp_path):
    out = tmp_path / "never"
    res = run_script(["run", "--out", str(out), "--set", "scan.alph=3"])
    assert res.returncode != 0
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert "scan.alph" in lines[0] and "alpha_deg" in lines[0]
    assert not out.exists(), "a rejected configuration must not create the output directory"


def test_bad_set_key_with_verbose_shows_traceback(tmp_path):
    res = run_script(["-v", "run", "--out", str(tmp_path / "never"), "--set", "scan.alph=3"])
    assert res.returncode != 0
    assert "Traceback (most recent call last)" in res.stderr
    assert "ConfigError" in res.stderr and "scan.alph" in res.stderr


def test_bad_set_value_is_one_line(tmp_path):
    res = run_script(["show-config", "--set", "scan.alpha_deg=200"])
    assert res.returncode != 0 and "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "scan.alpha_deg" in lines[0] and "200" in lines[0], res.stderr


# ------------------------------------------------------------------ show-config
SHOW_OVERRIDES = [
    "scan.alpha_deg=90",
    "scan.phi_b_deg=0.1",            # a float that must round-trip exactly
    "beam.edges_deg=[1.5, 6.0]",
    "engine.lmax=[95,95,47]",
    "engine.kmax=[4,16,16]",
    "sky.source=maps/my sky.fits",   # relative path with a blank: resolved against the cwd
    "sky.coord=e",                   # normalised to "E"
    "beam.main=beams/main.grd",
    "output.directory=2024",         # a string key keeps the raw text
    "output.figures=false",
]


def test_show_config_reloads_to_the_same_config(tmp_path, monkeypatch, capsys):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    rc = run_main(["show-config", *set_args(SHOW_OVERRIDES)])
    assert rc == 0
    text = capsys.readouterr().out
    expected = apply_overrides(RunConfig(), SHOW_OVERRIDES)
    assert expected != RunConfig()
    # load it from another directory: the printed paths must already be absolute
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "shown.toml").write_text(text, encoding="utf-8")
    monkeypatch.chdir(elsewhere)
    loaded = load_config(elsewhere / "shown.toml")
    assert loaded == expected
    assert loaded.scan.alpha_deg == 90.0 and loaded.scan.phi_b_deg == 0.1
    assert loaded.sky.source == str(work / "maps" / "my sky.fits")
    assert loaded.beam.main == str(work / "beams" / "main.grd")
    assert loaded.sky.coord == "E" and loaded.output.directory == "2024"


def test_show_config_of_a_file_resolves_against_its_directory(tmp_path, monkeypatch, capsys):
    cfg_dir = tmp_path / "cfg"
    cfg_dir.mkdir()
    cfg = cfg_dir / "my.toml"
    cfg.write_text('[beam]\nfar = "far.cut"\n[scan]\nn_spin = 7\n', encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    rc = run_main(["show-config", str(cfg), "--set", "scan.n_samples=9"])
    assert rc == 0
    shown = tmp_path / "shown.toml"
    shown.write_text(capsys.readouterr().out, encoding="utf-8")
    loaded = load_config(shown)
    assert loaded == apply_overrides(load_config(cfg), ["scan.n_samples=9"])
    assert loaded.beam.far == str(cfg_dir / "far.cut")
    assert (loaded.scan.n_spin, loaded.scan.n_samples) == (7, 9)


# ------------------------------------------------------------------ pattern
def test_pattern_writes_grasp_files_and_prints_table(tmp_path, capsys):
    out = tmp_path / "pat"
    rc = run_main(["pattern", "--out", str(out)])
    assert rc == 0
    assert {p.name for p in out.iterdir()} == {"main.grd", "intermediate.cut", "far.cut"}
    assert isinstance(pattern_from_grasp(out / "main.grd"), UVGridPattern)
    assert isinstance(pattern_from_grasp(out / "intermediate.cut"), CutPattern)
    assert isinstance(pattern_from_grasp(out / "far.cut"), CutPattern)

    text = capsys.readouterr().out
    rows = re.findall(r"^\s*(main|intermediate|far)\s+([\d.]+)\s+-\s+([\d.]+)\s+deg\s+([\d.]+)%\s*$",
                      text, flags=re.M)
    assert [r[0] for r in rows] == ["main", "intermediate", "far"], text
    bounds = [(float(r[1]), float(r[2])) for r in rows]
    assert bounds == [(0.0, 1.2), (1.2, 5.0), (5.0, 180.0)]
    frac = {r[0]: float(r[3]) / 100.0 for r in rows}
    assert sum(frac.values()) == pytest.approx(1.0, abs=3e-6)  # 4 printed decimals of a percent
    # reference targets (beams.reference.REFERENCE_TARGETS): ~0.6 % in 1.2-5 deg, ~1 % beyond 5 deg (10 % tolerance)
    assert frac["intermediate"] == pytest.approx(0.006, rel=0.1)
    assert frac["far"] == pytest.approx(0.01, rel=0.1)
    m = re.search(r"directivity_dbi\s+([-\d.eE+]+)", text)
    assert m is not None, text
    assert float(m.group(1)) == pytest.approx(49.36, abs=0.1)
    assert "fwhm_arcmin" in text and "max_db_beyond_110" in text


def test_pattern_into_unwritable_path_is_one_line_error(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a directory")
    res = run_script(["pattern", "--out", str(blocker / "sub")])
    assert res.returncode != 0 and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr


def test_run_engine_option_is_recorded(run_dir):
    """The engine the products came from is stated in tod.h5 and summary.json."""
    import json

    with h5py.File(run_dir / "tod.h5", "r") as f:
        assert f.attrs["engine"] == "harmonic"
    assert json.loads((run_dir / "summary.json").read_text())["engine"] == "harmonic"
    assert load_config(run_dir / "config.toml").engine.kind == "harmonic"
    assert np.isfinite(json.loads((run_dir / "summary.json").read_text())["pattern_integral"])
