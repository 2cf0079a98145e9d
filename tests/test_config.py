"""Configuration: paper defaults, TOML round trip, validation messages, overrides."""
from __future__ import annotations

import dataclasses
import math
import os
import re
import tomllib
from pathlib import Path

import pytest

from gsc_harmonic.config import (
    BeamConfig,
    ConfigError,
    EngineConfig,
    MissionConfig,
    OutputConfig,
    RunConfig,
    ScanConfig,
    SkyConfig,
    apply_overrides,
    config_from_dict,
    config_to_dict,
    config_to_toml,
    load_config,
)


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def roundtrip(cfg: RunConfig, tmp_path: Path, name: str = "rt.toml") -> RunConfig:
    return load_config(write(tmp_path / name, config_to_toml(cfg)))


# ---------------------------------------------------------------- defaults
def test_defaults_are_the_paper_case():
    cfg = load_config(None)
    assert cfg == RunConfig()
    s = cfg.scan
    assert (s.alpha_deg, s.theta_b_deg, s.phi_b_deg) == (80.0, 5.62, 126.03)
    assert (s.n_spin, s.n_samples, s.lambda0_deg) == (180, 180, 0.0)
    assert s.precession_beta_deg == 0.0  # no precession in the paper
    assert s.mission_days == 365.25 and s.precession_period_days == 182.625
    assert math.isclose(s.ring_duration_days, 365.25 / 180)  # 2 deg every ~2 days
    b = cfg.beam
    assert b.pattern == "reference" and b.main == b.intermediate == b.far == ""
    assert b.edges_deg == (1.2, 5.0)
    assert b.region_names == ("main", "intermediate", "far")
    assert b.apodise_deg == 0.0 and b.gaussian_fwhm_arcmin == 33.0
    assert b.ellipticity_axis_ratio == 1.0 and b.ellipticity_angle_deg == 0.0
    assert b.region_bounds_deg() == [("main", 0.0, 1.2), ("intermediate", 1.2, 5.0),
                                     ("far", 5.0, 180.0)]
    assert cfg.sky == SkyConfig(source="galaxy30", coord="G", seed=1234, nside=128)
    e = cfg.engine
    assert (e.kind, e.epsilon, e.precision, e.nthreads) == ("harmonic", 1e-5, "float64", 0)
    assert e.direct_nside == (1024, 512, 64)
    assert len(e.lmax) == len(e.kmax) == 3
    assert cfg.output == OutputConfig(nside=32, directory="", overwrite=False, figures=True)
    regions = cfg.region_engines()
    assert [r.name for r in regions] == ["main", "intermediate", "far"]
    assert [r.direct_nside for r in regions] == [1024, 512, 64]


def test_frozen():
    cfg = RunConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.scan.alpha_deg = 90.0  # type: ignore[misc]


def test_empty_file_gives_defaults(tmp_path):
    assert load_config(write(tmp_path / "empty.toml", "")) == RunConfig()


# -------------------------------------------------------------- round trip
def test_round_trip_defaults(tmp_path):
    cfg = RunConfig()
    text = config_to_toml(cfg)
    assert roundtrip(cfg, tmp_path) == cfg
    # every key is written, not only the non-defaults
    data = tomllib.loads(text)
    assert data == config_to_dict(cfg)
    assert set(data) == {"scan", "beam", "sky", "engine", "output", "mission"}
    assert len(data["scan"]) == len(dataclasses.fields(ScanConfig))


def test_round_trip_awkward_values(tmp_path):
    weird_dir = 'out "quoted" \\ back\tslash \u00e9 \x01'
    cfg = config_from_dict({
        "scan": {"alpha_deg": 0.1 + 0.2, "theta_b_deg": 1e-300, "lambda0_deg": -1.5e17,
                 "n_spin": 7},
        "beam": {"edges_deg": [1.0 / 3.0, 2], "region_names": ["a", "b_2", "c"],
                 "apodise_deg": 0.125},
        "engine": {"epsilon": 1e-13, "lmax": [10, 20, 30], "kmax": [0, 20, 1],
                   "direct_nside": [1, 2, 4]},
        "output": {"directory": weird_dir, "overwrite": True, "figures": False},
    })
    back = roundtrip(cfg, tmp_path)
    assert back == cfg
    assert back.scan.alpha_deg == 0.1 + 0.2  # exact, via repr
    assert back.output.directory == weird_dir
    assert isinstance(back.beam.edges_deg[1], float)


def test_round_trip_after_overrides(tmp_path):
    cfg = apply_overrides(RunConfig(), [
        "scan.alpha_deg=90", "engine.kind=direct", "sky.source=spot_ngp",
        "beam.edges_deg=[2.0]", "beam.region_names=['main', 'far']",
        "engine.lmax=[255, 127]", "engine.kmax=[4, 127]", "engine.direct_nside=[256, 32]",
    ])
    assert cfg.scan.alpha_deg == 90.0 and cfg.engine.kind == "direct"
    assert cfg.region_names == ("main", "far")
    assert roundtrip(cfg, tmp_path) == cfg


def test_written_back_resolved_paths_round_trip(tmp_path):
    (tmp_path / "cfg").mkdir()
    path = write(tmp_path / "cfg" / "run.toml",
                 '[beam]\nmain = "beams/main.grd"\n[sky]\nsource = "maps/sky.fits"\n')
    cfg = load_config(path)
    # the resolved file, written elsewhere, still points at the same files
    (tmp_path / "elsewhere").mkdir()
    assert roundtrip(cfg, tmp_path / "elsewhere") == cfg


# -------------------------------------------------------------- paths
def test_relative_paths_resolved_against_config_dir(tmp_path, monkeypatch):
    cfg_dir = tmp_path / "configs"
    cfg_dir.mkdir()
    write(cfg_dir / "mine.toml", '[beam]\nmain = "grasp/main.grd"\n'
          'intermediate = "../inter.cut"\nfar = "/abs/far.cut"\n'
          '[sky]\nsource = "sky.fits.gz"\n')
    monkeypatch.chdir(tmp_path)  # the working directory must not matter
    cfg = load_config(Path("configs") / "mine.toml")
    assert cfg.beam.main == str((cfg_dir / "grasp" / "main.grd").resolve())
    assert cfg.beam.intermediate == str((tmp_path / "inter.cut").resolve())
    assert cfg.beam.far == os.path.normpath("/abs/far.cut")
    assert cfg.sky.source == str((cfg_dir / "sky.fits.gz").resolve())
    assert cfg.sky.is_file
    assert cfg.beam.region_files == {"main": cfg.beam.main,
                                     "intermediate": cfg.beam.intermediate,
                                     "far": cfg.beam.far}


def test_builtin_sky_name_is_not_a_path(tmp_path):
    cfg = load_config(write(tmp_path / "c.toml", '[sky]\nsource = "slab_galactic"\n'))
    assert cfg.sky.source == "slab_galactic" and not cfg.sky.is_file


def test_grasp_file_suffix_checked(tmp_path):
    with pytest.raises(ConfigError, match=r"beam\.main.*\.grd or \.cut"):
        load_config(write(tmp_path / "c.toml", '[beam]\nmain = "main.txt"\n'))


def test_file_for_region_not_in_names():
    with pytest.raises(ConfigError, match=r"beam\.far.*not in"):
        config_from_dict({"beam": {"edges_deg": [1.2], "region_names": ["main", "rest"],
                                   "far": "/x/far.cut"},
                          "engine": {"lmax": [8, 8], "kmax": [1, 1], "direct_nside": [8, 8]}})


# -------------------------------------------------------------- unknown names
def test_unknown_key_suggests_closest(tmp_path):
    path = write(tmp_path / "paper.toml", "[scan]\nalpha = 80.0\n")
    with pytest.raises(ConfigError) as exc:
        load_config(path)
    msg = str(exc.value)
    assert "unknown key 'scan.alpha'" in msg
    assert str(path) in msg
    assert "did you mean 'alpha_deg'?" in msg


def test_unknown_section_suggests_closest(tmp_path):
    path = write(tmp_path / "paper.toml", "[egnine]\nkind = 'direct'\n")
    with pytest.raises(ConfigError, match=r"unknown section '\[egnine\]'.*did you mean 'engine'"):
        load_config(path)


def test_unknown_key_without_close_match():
    with pytest.raises(ConfigError) as exc:
        config_from_dict({"output": {"zzzzqq": 1}})
    assert "unknown key 'output.zzzzqq' in <dict>" in str(exc.value)
    assert "did you mean" not in str(exc.value)


def test_section_must_be_a_table(tmp_path):
    with pytest.raises(ConfigError, match="must be a table"):
        load_config(write(tmp_path / "c.toml", "scan = 3\n"))


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(ConfigError, match="not found.*nope.toml"):
        load_config(tmp_path / "nope.toml")
    with pytest.raises(ConfigError, match=r"bad\.toml is not valid TOML"):
        load_config(write(tmp_path / "bad.toml", "[scan\nalpha_deg = \n"))


# -------------------------------------------------------------- types
@pytest.mark.parametrize("section, key, toml_value, fragment", [
    ("scan", "alpha_deg", '"eighty"', "expected a number, got str"),
    ("scan", "alpha_deg", "true", "expected a number, got bool"),
    ("scan", "n_spin", "180.0", "expected an integer, got float"),
    ("scan", "n_samples", "true", "expected an integer, got bool"),
    ("scan", "n_spin", '"180"', "expected an integer, got str"),
    ("sky", "seed", "1.5", "expected an integer, got float"),
    ("sky", "source", "3", "expected a string, got int"),
    ("output", "overwrite", "1", "expected true or false, got int"),
    ("output", "figures", '"yes"', "expected true or false, got str"),
    ("beam", "edges_deg", "1.2", "expected a list, got float"),
    ("beam", "edges_deg", '[1.2, "5"]', "element 1: expected a number, got str"),
    ("engine", "lmax", "[383, 383.0, 191]", "element 1: expected an integer, got float"),
    ("beam", "region_names", '"main"', "expected a list, got str"),
    ("scan", "mission_days", "1979-05-27", "expected a number, got date"),
])
def test_ill_typed_values(tmp_path, section, key, toml_value, fragment):
    path = write(tmp_path / "typed.toml", f"[{section}]\n{key} = {toml_value}\n")
    with pytest.raises(ConfigError) as exc:
        load_config(path)
    msg = str(exc.value)
    assert f"'{section}.{key}'" in msg and str(path) in msg and fragment in msg


def test_int_accepted_for_float():
    cfg = config_from_dict({"scan": {"alpha_deg": 90}, "beam": {"edges_deg": [1, 5]}})
    assert cfg.scan.alpha_deg == 90.0 and isinstance(cfg.scan.alpha_deg, float)
    assert cfg.beam.edges_deg == (1.0, 5.0) and all(isinstance(e, float)
                                                    for e in cfg.beam.edges_deg)


def test_lower_case_coord_normalised():
    assert SkyConfig(coord="e").coord == "E"


# -------------------------------------------------------------- ranges
@pytest.mark.parametrize("section, values, key", [
    ("scan", {"alpha_deg": 0.0}, "scan.alpha_deg"),
    ("scan", {"alpha_deg": 180.0}, "scan.alpha_deg"),
    ("scan", {"theta_b_deg": 90.0}, "scan.theta_b_deg"),
    ("scan", {"theta_b_deg": -0.1}, "scan.theta_b_deg"),
    ("scan", {"phi_b_deg": 360.0}, "scan.phi_b_deg"),
    ("scan", {"n_spin": 0}, "scan.n_spin"),
    ("scan", {"n_samples": -3}, "scan.n_samples"),
    ("scan", {"precession_beta_deg": 90.0}, "scan.precession_beta_deg"),
    ("scan", {"precession_period_days": 0.0}, "scan.precession_period_days"),
    ("scan", {"mission_days": -1.0}, "scan.mission_days"),
    ("scan", {"lambda0_deg": float("nan")}, "scan.lambda0_deg"),
    ("beam", {"pattern": "airy"}, "beam.pattern"),
    ("beam", {"edges_deg": [5.0, 1.2]}, "beam.edges_deg"),
    ("beam", {"edges_deg": [1.2, 1.2]}, "beam.edges_deg"),
    ("beam", {"edges_deg": [0.0, 5.0]}, "beam.edges_deg"),
    ("beam", {"edges_deg": [1.2, 180.0]}, "beam.edges_deg"),
    ("beam", {"region_names": ["main", "far"]}, "beam.region_names"),
    ("beam", {"region_names": ["main", "main", "far"]}, "beam.region_names"),
    ("beam", {"region_names": ["main", "inter mediate", "far"]}, "beam.region_names"),
    ("beam", {"apodise_deg": -0.1}, "beam.apodise_deg"),
    ("beam", {"apodise_deg": 2.4}, "beam.apodise_deg"),  # taper would cross theta = 0
    ("beam", {"apodise_deg": 1.0, "edges_deg": [1.2, 1.8]}, "beam.apodise_deg"),  # overlap
    ("beam", {"gaussian_fwhm_arcmin": 0.0}, "beam.gaussian_fwhm_arcmin"),
    ("beam", {"ellipticity_axis_ratio": 0.5}, "beam.ellipticity_axis_ratio"),
    ("sky", {"source": "galaxy31"}, "sky.source"),
    ("sky", {"source": "map.txt"}, "sky.source"),
    ("sky", {"coord": "Q"}, "sky.coord"),
    ("sky", {"seed": -1}, "sky.seed"),
    ("sky", {"nside": 100}, "sky.nside"),
    ("engine", {"kind": "fast"}, "engine.kind"),
    ("engine", {"epsilon": 1e-14}, "engine.epsilon"),
    ("engine", {"epsilon": 0.5}, "engine.epsilon"),
    ("engine", {"precision": "float16"}, "engine.precision"),
    ("engine", {"nthreads": -1}, "engine.nthreads"),
    ("engine", {"direct_nside": [1024, 500, 64]}, "engine.direct_nside"),
    ("engine", {"lmax": [0, 383, 191]}, "engine.lmax"),
    ("engine", {"kmax": [8, 400, 64]}, "engine.kmax"),  # kmax > lmax
    ("engine", {"kmax": [-1, 32, 64]}, "engine.kmax"),
    ("output", {"nside": 0}, "output.nside"),
    ("output", {"nside": 48}, "output.nside"),
])
def test_out_of_range_values(section, values, key):
    with pytest.raises(ConfigError) as exc:
        config_from_dict({section: values}, source="range.toml")
    msg = str(exc.value)
    assert f"'{key}' in range.toml" in msg
    value = next(iter(values.values())) if len(values) == 1 else values.get("apodise_deg")
    assert repr(value)[:4] in msg or str(value)[:4] in msg


def test_range_boundaries_accepted():
    ScanConfig(theta_b_deg=0.0, phi_b_deg=0.0, precession_beta_deg=89.9, n_spin=1,
               n_samples=1)
    EngineConfig(epsilon=1e-13)
    EngineConfig(epsilon=1e-1)
    BeamConfig(edges_deg=(), region_names=("full",))
    BeamConfig(apodise_deg=1.0)


def test_direct_construction_is_validated():
    with pytest.raises(ConfigError, match="'scan.alpha_deg'"):
        ScanConfig(alpha_deg=-5.0)
    with pytest.raises(ConfigError, match="expected a ScanConfig"):
        RunConfig(scan={"alpha_deg": 80.0})  # type: ignore[arg-type]


def test_per_region_list_length_mismatch(tmp_path):
    path = write(tmp_path / "len.toml", "[engine]\nlmax = [383, 191]\n")
    with pytest.raises(ConfigError) as exc:
        load_config(path)
    msg = str(exc.value)
    assert "'engine.lmax'" in msg and str(path) in msg and "3 regions" in msg


def test_per_region_lists_follow_region_count():
    cfg = config_from_dict({
        "beam": {"edges_deg": [1.2, 5.0, 30.0],
                 "region_names": ["main", "intermediate", "far", "back"]},
        "engine": {"lmax": [383, 383, 191, 95], "kmax": [8, 32, 64, 64],
                   "direct_nside": [1024, 512, 64, 32]},
    })
    assert [r.name for r in cfg.region_engines()] == ["main", "intermediate", "far", "back"]
    with pytest.raises(ConfigError, match=r"'engine.kmax'.*4 regions"):
        config_from_dict({
            "beam": {"edges_deg": [1.2, 5.0, 30.0],
                     "region_names": ["main", "intermediate", "far", "back"]},
            "engine": {"lmax": [383, 383, 191, 95], "direct_nside": [1024, 512, 64, 32]},
        })


# -------------------------------------------------------------- overrides
def test_override_parsing_types():
    cfg = apply_overrides(RunConfig(), [
        "scan.alpha_deg=90",             # int -> float
        "scan.theta_b_deg = 4.5",        # spaces around '='
        "scan.n_spin=360",               # int
        "beam.edges_deg=[1.5, 6]",       # list of numbers
        "sky.source=spot_ngp",           # bare string
        'sky.coord="E"',                 # quoted string
        "engine.epsilon=1e-7",           # exponent float
        "engine.lmax=[511, 255, 127]",   # list of ints
        "output.overwrite=true",         # bool
        "output.directory=runs/a b",     # bare string with a space and slash
    ])
    assert cfg.scan.alpha_deg == 90.0 and isinstance(cfg.scan.alpha_deg, float)
    assert cfg.scan.theta_b_deg == 4.5
    assert cfg.scan.n_spin == 360
    assert cfg.beam.edges_deg == (1.5, 6.0)
    assert cfg.sky.source == "spot_ngp" and cfg.sky.coord == "E"
    assert cfg.engine.epsilon == 1e-7
    assert cfg.engine.lmax == (511, 255, 127)
    assert cfg.output.overwrite is True
    assert cfg.output.directory == "runs/a b"
    # a string key keeps the raw text even when it would parse as a number
    assert apply_overrides(cfg, ["output.directory=2024"]).output.directory == "2024"
    # untouched keys keep their values
    assert cfg.scan.phi_b_deg == 126.03 and cfg.engine.kmax == RunConfig().engine.kmax


def test_override_later_wins_and_original_untouched():
    base = RunConfig()
    cfg = apply_overrides(base, ["scan.alpha_deg=85", "scan.alpha_deg=90"])
    assert cfg.scan.alpha_deg == 90.0 and base.scan.alpha_deg == 80.0
    assert apply_overrides(base, []) == base


def test_override_unknown_names_the_override():
    with pytest.raises(ConfigError, match=r"unknown key 'scan.alpha' in override "
                                          r"'scan.alpha=90'; did you mean 'alpha_deg'\?"):
        apply_overrides(RunConfig(), ["scan.alpha=90"])
    with pytest.raises(ConfigError, match=r"unknown section 'sacn'.*did you mean 'scan'"):
        apply_overrides(RunConfig(), ["sacn.alpha_deg=90"])
    for bad in ["scan.alpha_deg", "alpha_deg=90", "a.b.c=1", ".x=1"]:
        with pytest.raises(ConfigError, match="malformed override"):
            apply_overrides(RunConfig(), [bad])


def test_override_invalid_value_names_the_override():
    with pytest.raises(ConfigError) as exc:
        apply_overrides(RunConfig(), ["sky.seed=3", "scan.n_spin=1.5"])
    msg = str(exc.value)
    assert "'scan.n_spin'" in msg and "--set 'scan.n_spin=1.5'" in msg
    assert "sky.seed" not in msg


def test_override_coupled_keys_any_order():
    items = ["engine.lmax=[100, 50]", "engine.kmax=[4, 50]", "engine.direct_nside=[256, 64]",
             "beam.region_names=['main', 'rest']", "beam.edges_deg=[3.0]"]
    a = apply_overrides(RunConfig(), items)
    b = apply_overrides(RunConfig(), items[::-1])
    assert a == b and a.region_names == ("main", "rest")


def test_override_relative_path_against_cwd(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    cfg = apply_overrides(RunConfig(), ["beam.main=beams/m.grd"])
    assert cfg.beam.main == str((tmp_path / "beams" / "m.grd").resolve())


@pytest.mark.parametrize("overrides, key", [
    (["sky.cmb_r=0.01"], "sky.cmb_r"),                                      # galaxy30 has no tensor ratio
    (['sky.source="galaxy30_pol"', "sky.cmb_r=0.01"], "sky.cmb_r"),
    (['sky.pol_convention="IAU"'], "sky.pol_convention"),                   # a built-in sky is COSMO
    (['sky.source="galaxy30_pol"', 'sky.pol_convention="IAU"'], "sky.pol_convention"),
])
def test_options_of_another_kind_of_sky_are_refused(overrides, key):
    with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
        apply_overrides(RunConfig(), overrides)


def test_options_of_their_own_sky_are_accepted():
    cfg = apply_overrides(RunConfig(), ['sky.source="cmb_pol"', "sky.cmb_r=0.01"])
    assert cfg.sky.cmb_r == 0.01
    cfg = apply_overrides(RunConfig(), ['sky.source="maps/x.fits"', 'sky.pol_convention="IAU"'])
    assert cfg.sky.pol_convention == "IAU"


# -------------------------------------------------------------- mutation audit: gaps closed
# Each test below pins a documented value or rule that a deliberate bug (a bound, a default, a
# dropped check) left untested; the expected values come from the docstrings and docs, not the code.
@pytest.mark.parametrize("names", [("main", "2nd", "far"), ("main", "inter mediate", "far"), ("main", "", "far")])
def test_region_names_must_be_identifiers(names):
    # BeamConfig: "unique identifiers; used as HDF5 dataset and FITS column names": no leading digit
    with pytest.raises(ConfigError) as exc:
        BeamConfig(region_names=names)
    assert exc.value.key == "beam.region_names" and repr(list(names)) in str(exc.value)
    assert BeamConfig(region_names=("_main", "i2", "F")).region_names == ("_main", "i2", "F")


@pytest.mark.parametrize("name", ["1a", "a b", "a-b", ""])
def test_detector_names_must_be_identifiers(name):
    # ScanConfig.detector_names: "one label per detector (identifiers, unique)"
    with pytest.raises(ConfigError) as exc:
        ScanConfig(detector_names=(name,))
    assert exc.value.key == "scan.detector_names" and repr(name) in str(exc.value)
    assert ScanConfig(detector_names=("_d1",)).detectors()[0].name == "_d1"


def test_detector_names_must_be_unique():
    with pytest.raises(ConfigError, match=r"'scan\.detector_names'.*\['a', 'a'\].*unique"):
        ScanConfig(detector_names=("a", "a"), detector_psi_pol_deg=(0.0, 45.0))
    with pytest.raises(ConfigError, match=r"'scan\.detector_names'.*unique"):
        ScanConfig(preset="planck", detector_names=("a", "b", "a", "c"))


def test_planck_preset_defaults_are_the_documented_ones():
    # ScanConfig docstring: alpha 85 deg, 1 rpm, 32.5 Hz, 1-h periods, 360 / 365.25 deg per day, stepped
    s = ScanConfig(preset="planck")
    assert (s.boresight_alpha_deg, s.spin_rpm, s.sample_rate_hz) == (85.0, 1.0, 32.5)
    assert s.pointing_period_s == 3600.0 and s.axis_motion == "stepped"
    assert s.spin_axis_rate_deg_per_day == 360.0 / 365.25
    # "follows the Sun: 2.4641 arcmin per 1-h period" (deg/day x 1/24 day x 60 arcmin/deg)
    assert abs(s.spin_axis_rate_deg_per_day * (s.pointing_period_s / 86400.0) * 60.0 - 2.4641) < 5e-5
    # shared keys: a Julian year, precession period half of it
    assert (s.mission_days, s.precession_period_days, s.precession_beta_deg) == (365.25, 182.625, 0.0)


def test_spin_period_is_seconds_per_revolution():
    # spin_period_s = 60 / spin_rpm: 1 rpm is a 60-s spin, 2.5 rpm a 24-s one
    assert ScanConfig(preset="planck").spin_period_s == 60.0
    assert ScanConfig(preset="planck", spin_rpm=2.5).spin_period_s == 24.0


_PAPER_ONLY_VALUES = {"alpha_deg": 90.0, "theta_b_deg": 4.0, "phi_b_deg": 100.0, "n_spin": 7, "n_samples": 9}
_PLANCK_ONLY_VALUES = {"boresight_alpha_deg": 80.0, "spin_rpm": 2.0, "sample_rate_hz": 50.0,
                       "pointing_period_s": 1800.0, "spin_axis_rate_deg_per_day": 0.0,
                       "axis_motion": "continuous", "detector_theta_b_deg": [4.0], "detector_phi_b_deg": [150.0]}


@pytest.mark.parametrize("preset, key, value",
                         [("planck", k, v) for k, v in _PAPER_ONLY_VALUES.items()]
                         + [("paper", k, v) for k, v in _PLANCK_ONLY_VALUES.items()])
def test_a_key_of_the_other_preset_is_refused(preset, key, value):
    # ScanConfig.preset: "A key of the other preset must keep its default (an error otherwise)"
    with pytest.raises(ConfigError) as exc:
        config_from_dict({"scan": {"preset": preset, key: value}}, source="p.toml")
    msg = str(exc.value)
    assert exc.value.key == f"scan.{key}" and f"'scan.{key}' in p.toml" in msg
    assert f"not read by the {preset!r} preset" in msg
    # the same value under its own preset is accepted
    own = "paper" if preset == "planck" else "planck"
    one_detector = {"detector_names": ["d"], "detector_theta_b_deg": [4.0], "detector_phi_b_deg": [150.0],
                    "detector_psi_pol_deg": [0.0]}
    detectors = one_detector if key.startswith("detector_") else {}
    scan = config_from_dict({"scan": {"preset": own, **detectors, key: value}}).scan
    assert getattr(scan, key) == (tuple(value) if isinstance(value, list) else value)


def test_legacy_detector_lists_are_read_as_given_by_the_planck_preset():
    # only a *paper*-preset file holding the old planck default is read as the paper's default
    legacy = dict(detector_names=("lfi30_a", "lfi30_b"), detector_theta_b_deg=(5.62, 5.62),
                  detector_phi_b_deg=(126.03, 233.97), detector_psi_pol_deg=(0.0, 0.0))
    dets = ScanConfig(preset="planck", **legacy).detectors()
    assert dets == (("lfi30_a", 5.62, 126.03, 0.0), ("lfi30_b", 5.62, 233.97, 0.0))


def test_zero_samples_per_ring_is_refused():
    # n_samples >= 1 (and n_spin >= 1): the bound itself, not only a negative value
    for key in ("n_samples", "n_spin"):
        with pytest.raises(ConfigError, match=rf"'scan\.{key}'.*0.*must satisfy 1 <= {key}"):
            ScanConfig(**{key: 0})


def test_apodisation_taper_must_stay_below_180_degrees():
    # BeamConfig.apodise_deg: each taper [edge - w/2, edge + w/2] must stay inside the open (0, 180)
    with pytest.raises(ConfigError) as exc:
        BeamConfig(edges_deg=(1.2, 179.0), apodise_deg=2.0)  # 179 + 1 reaches 180
    assert exc.value.key == "beam.apodise_deg" and "2.0" in str(exc.value)
    assert BeamConfig(edges_deg=(1.2, 179.0), apodise_deg=1.9).apodise_deg == 1.9  # 179.95 < 180
    with pytest.raises(ConfigError, match=r"'beam\.apodise_deg'"):
        BeamConfig(edges_deg=(1.2, 179.5), apodise_deg=2.0)  # 180.5: beyond the pole


def test_seed_zero_is_valid():
    # SkyConfig.seed: ">= 0"
    assert SkyConfig(seed=0).seed == 0
    with pytest.raises(ConfigError, match=r"'sky\.seed'.*-1"):
        SkyConfig(seed=-1)


def test_documented_engine_and_mission_defaults():
    # docs/performance.md and docs/polarization.md: the default lmax/kmax are [383, 383, 191] / [8, 32, 64]
    e = EngineConfig()
    assert (e.lmax, e.kmax) == ((383, 383, 191), (8, 32, 64))
    # docs/mission.md: chunks of 24 one-hour periods by default; ring sets are the default
    m = RunConfig().mission
    assert m.chunk_periods == 24 and m.ring_set_reuse is True
    # every MissionConfig default is the one its docstring states ("Default ``...``", TOML spelling)
    doc = MissionConfig.__doc__
    for f in dataclasses.fields(MissionConfig):
        block = re.search(rf"^    {f.name} : .*?(?=^    \w+ : |\Z)", doc, re.M | re.S)
        assert block, f.name
        stated = re.search(r"Default ``(.+?)``", block.group(0))
        assert stated, f"MissionConfig.{f.name}: no default stated"
        assert tomllib.loads(f"v = {stated.group(1)}")["v"] == f.default, f.name


def test_kmax_may_equal_lmax_but_not_exceed_it():
    # EngineConfig: "kmax <= lmax" per region: the boundary is accepted, one more refused
    assert EngineConfig(lmax=(10, 10, 10), kmax=(0, 10, 10)).kmax == (0, 10, 10)
    with pytest.raises(ConfigError, match=r"'engine\.kmax'.*\[0, 10, 11\].*element 2 exceeds engine\.lmax\[2\] = 10"):
        EngineConfig(lmax=(10, 10, 10), kmax=(0, 10, 11))


def test_file_suffixes_are_case_insensitive(tmp_path):
    # config.choices: GRASP_SUFFIXES and FITS_SUFFIXES are accepted in any case
    b = BeamConfig(main="/x/MAIN.GRD", far="/x/Far.Cut")
    assert (b.main, b.far) == ("/x/MAIN.GRD", "/x/Far.Cut")
    cfg = load_config(write(tmp_path / "c.toml", '[sky]\nsource = "SKY.FITS.GZ"\n'))
    assert cfg.sky.source == str(tmp_path.resolve() / "SKY.FITS.GZ") and cfg.sky.is_file


def test_home_directory_in_a_path_is_expanded(tmp_path, monkeypatch):
    # toml_io._resolve_path: "~" is expanded (then the path is absolute and normalised)
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    cfg = config_from_dict({"beam": {"main": "~/beams/../beams/m.grd"}, "sky": {"source": "~/sky.fits"}},
                           base_dir=tmp_path / "elsewhere")
    assert cfg.beam.main == str(tmp_path / "home" / "beams" / "m.grd")
    assert cfg.sky.source == str(tmp_path / "home" / "sky.fits")


def test_file_that_is_not_utf8_is_a_config_error_naming_it(tmp_path):
    # load_config: a file that cannot be read as TOML (which is UTF-8) raises ConfigError naming the file
    path = tmp_path / "latin1.toml"
    path.write_bytes(b"[output]\ndirectory = \"r\xe9sultats\"\n")  # latin-1 e-acute: not UTF-8
    with pytest.raises(ConfigError) as exc:
        load_config(path)
    assert str(path) in str(exc.value) and "\n" not in str(exc.value)


def test_written_toml_is_headed_by_the_package_version():
    # config_to_toml: "TOML text, headed by a comment naming the package version"
    from gsc_harmonic import __version__

    first = config_to_toml(RunConfig()).splitlines()[0]
    assert first.startswith("#") and f"gsc_harmonic {__version__}" in first


def test_configuration_that_is_not_a_table_is_a_config_error():
    # config_from_dict: a non-mapping is a ConfigError naming its source, not an AttributeError
    with pytest.raises(ConfigError, match=r"configuration from x\.toml must be a table, got list"):
        config_from_dict([("scan", {})], source="x.toml")  # type: ignore[arg-type]


def test_unknown_sky_source_is_shown_as_given(tmp_path):
    # only a FITS path is resolved against the file's directory; a misspelt built-in name is quoted as written
    with pytest.raises(ConfigError) as exc:
        load_config(write(tmp_path / "c.toml", '[sky]\nsource = "galaxy31"\n'))
    assert exc.value.value == "galaxy31" and "'sky.source'" in str(exc.value) and " 'galaxy31' " in str(exc.value)


def test_override_bare_string_is_stripped():
    # apply_overrides: spaces around '=' do not reach the value, for a bare string as for a number
    cfg = apply_overrides(RunConfig(), ["sky.source = spot_ngp ", "engine.kind= direct"])
    assert (cfg.sky.source, cfg.engine.kind) == ("spot_ngp", "direct")
