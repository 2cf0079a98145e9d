"""Range checks of the planck preset's ``[scan]`` keys and of the ``[mission]`` keys.

For each numeric key: a value just outside its range is a ConfigError whose message names the
``section.key``, the file and the value; the valid value at the boundary (or the nearest float
inside an open bound, ``math.nextafter``) is accepted.  The ranges are the ones documented in
:class:`gsc_harmonic.config.ScanConfig` and :class:`gsc_harmonic.config.MissionConfig`.
"""
from __future__ import annotations

import math

import pytest

from gsc_harmonic.config import ConfigError, config_from_dict

PLANCK = {"preset": "planck"}
#: one detector, so that the per-detector lists can be set one value at a time
ONE_DET = {"detector_names": ["d0"], "detector_theta_b_deg": [4.0], "detector_phi_b_deg": [150.0],
           "detector_psi_pol_deg": [0.0]}
BELOW_90 = math.nextafter(90.0, 0.0)
BELOW_180 = math.nextafter(180.0, 0.0)
BELOW_360 = math.nextafter(360.0, 0.0)
ABOVE_0 = math.nextafter(0.0, 1.0)


def _planck(**keys):
    return {"scan": {**PLANCK, **keys}}


def _one_detector(key, value):
    return {"scan": {**PLANCK, **ONE_DET, key: [value]}}


def _shown(value):
    """How the error shows the value: repr of the float / int / list given."""
    return repr(value)


BAD = [
    # (config, key, value shown)
    (_planck(boresight_alpha_deg=0.0), "scan.boresight_alpha_deg", 0.0),
    (_planck(boresight_alpha_deg=180.0), "scan.boresight_alpha_deg", 180.0),
    (_planck(boresight_alpha_deg=-10.0), "scan.boresight_alpha_deg", -10.0),
    (_planck(spin_rpm=0.0), "scan.spin_rpm", 0.0),                     # zero spin rate
    (_planck(spin_rpm=-1.0), "scan.spin_rpm", -1.0),
    # 2 samples per spin is the least (Nyquist of the spin): 1 Hz and 30.5 rpm give 1.97
    (_planck(sample_rate_hz=1.0, spin_rpm=30.5), "scan.spin_rpm", 30.5),
    (_planck(sample_rate_hz=0.0), "scan.sample_rate_hz", 0.0),
    (_planck(sample_rate_hz=-32.5), "scan.sample_rate_hz", -32.5),
    (_planck(pointing_period_s=0.0), "scan.pointing_period_s", 0.0),   # negative / zero durations
    (_planck(pointing_period_s=-3600.0), "scan.pointing_period_s", -3600.0),
    # a pointing period must hold one sample: 0.49 s at 2 Hz holds 0.98
    (_planck(sample_rate_hz=2.0, spin_rpm=60.0, pointing_period_s=0.49), "scan.pointing_period_s", 0.49),
    (_planck(spin_axis_rate_deg_per_day=math.inf), "scan.spin_axis_rate_deg_per_day", math.inf),
    (_planck(spin_axis_rate_deg_per_day=math.nan), "scan.spin_axis_rate_deg_per_day", math.nan),
    (_planck(mission_days=0.0), "scan.mission_days", 0.0),
    (_planck(mission_days=-1.0), "scan.mission_days", -1.0),
    (_planck(precession_beta_deg=90.0), "scan.precession_beta_deg", 90.0),
    (_planck(precession_beta_deg=-0.5), "scan.precession_beta_deg", -0.5),
    (_planck(precession_period_days=0.0), "scan.precession_period_days", 0.0),
    (_planck(precession_period_days=-182.625), "scan.precession_period_days", -182.625),
    (_planck(lambda0_deg=math.inf), "scan.lambda0_deg", math.inf),
    (_planck(axis_motion="wobbling"), "scan.axis_motion", "wobbling"),
    (_one_detector("detector_theta_b_deg", 90.0), "scan.detector_theta_b_deg", [90.0]),
    (_one_detector("detector_theta_b_deg", -0.1), "scan.detector_theta_b_deg", [-0.1]),
    (_one_detector("detector_phi_b_deg", 360.0), "scan.detector_phi_b_deg", [360.0]),
    (_one_detector("detector_phi_b_deg", -0.1), "scan.detector_phi_b_deg", [-0.1]),
    (_one_detector("detector_psi_pol_deg", math.nan), "scan.detector_psi_pol_deg", [math.nan]),
    ({"mission": {"chunk_periods": 0}}, "mission.chunk_periods", 0),      # chunk sizes <= 0
    ({"mission": {"chunk_periods": -24}}, "mission.chunk_periods", -24),
    ({"mission": {"chunk_periods": 1.5}}, "mission.chunk_periods", 1.5),
    ({"mission": {"tod_precision": "float16"}}, "mission.tod_precision", "float16"),
    ({"mission": {"compression": "zstd"}}, "mission.compression", "zstd"),
    ({"mission": {"ring_set_reuse": 1}}, "mission.ring_set_reuse", 1),
    ({"mission": {"write_tod": "yes"}}, "mission.write_tod", "yes"),
    ({"mission": {"write_pointing": 0}}, "mission.write_pointing", 0),
]


@pytest.mark.parametrize("cfg, key, value", BAD, ids=[f"{k}={v!r}" for _, k, v in BAD])
def test_out_of_range_value_names_key_file_and_value(cfg, key, value):
    with pytest.raises(ConfigError) as exc:
        config_from_dict(cfg, source="ranges.toml")
    msg = str(exc.value)
    assert exc.value.key == key and f"'{key}' in ranges.toml" in msg, msg
    assert _shown(value) in msg, msg
    assert "\n" not in msg  # the CLI prints it on one line


GOOD = [
    # (config, key, value): the valid value at the boundary is accepted and kept
    (_planck(boresight_alpha_deg=ABOVE_0), "boresight_alpha_deg", ABOVE_0),
    (_planck(boresight_alpha_deg=BELOW_180), "boresight_alpha_deg", BELOW_180),
    (_planck(spin_rpm=ABOVE_0), "spin_rpm", ABOVE_0),
    # exactly 2 samples per spin: 2 Hz at 60 rpm (2 * 60 / 60 = 2, exact in binary)
    (_planck(sample_rate_hz=2.0, spin_rpm=60.0), "spin_rpm", 60.0),
    (_planck(sample_rate_hz=1.0 / 30.0), "sample_rate_hz", 1.0 / 30.0),  # 2 samples per 1-rpm spin
    # exactly 1 sample per pointing period: 0.5 s at 2 Hz
    (_planck(sample_rate_hz=2.0, spin_rpm=60.0, pointing_period_s=0.5), "pointing_period_s", 0.5),
    (_planck(spin_axis_rate_deg_per_day=0.0), "spin_axis_rate_deg_per_day", 0.0),     # a fixed spin axis
    (_planck(spin_axis_rate_deg_per_day=-1.0), "spin_axis_rate_deg_per_day", -1.0),   # retrograde: allowed
    (_planck(mission_days=ABOVE_0), "mission_days", ABOVE_0),          # rounded up to one pointing period
    (_planck(precession_beta_deg=0.0), "precession_beta_deg", 0.0),
    (_planck(precession_beta_deg=BELOW_90), "precession_beta_deg", BELOW_90),
    (_planck(precession_period_days=ABOVE_0), "precession_period_days", ABOVE_0),
    (_planck(lambda0_deg=-720.0), "lambda0_deg", -720.0),              # an angle: any finite value
    (_planck(axis_motion="continuous"), "axis_motion", "continuous"),
    (_one_detector("detector_theta_b_deg", 0.0), "detector_theta_b_deg", (0.0,)),
    (_one_detector("detector_theta_b_deg", BELOW_90), "detector_theta_b_deg", (BELOW_90,)),
    (_one_detector("detector_phi_b_deg", 0.0), "detector_phi_b_deg", (0.0,)),
    (_one_detector("detector_phi_b_deg", BELOW_360), "detector_phi_b_deg", (BELOW_360,)),
    (_one_detector("detector_psi_pol_deg", -400.0), "detector_psi_pol_deg", (-400.0,)),
]


@pytest.mark.parametrize("cfg, key, value", GOOD, ids=[f"{k}={v!r}" for _, k, v in GOOD])
def test_boundary_value_of_a_planck_scan_key_is_accepted(cfg, key, value):
    scan = config_from_dict(cfg, source="ranges.toml").scan
    assert getattr(scan, key) == value  # exact: the value is stored as given


@pytest.mark.parametrize("section, key, value", [
    ("mission", "chunk_periods", 1),
    ("mission", "tod_precision", "float32"),
    ("mission", "compression", "none"),
    ("mission", "ring_set_reuse", False),
    ("mission", "write_tod", False),
    ("mission", "write_pointing", True),
])
def test_boundary_value_of_a_mission_key_is_accepted(section, key, value):
    cfg = config_from_dict({"scan": PLANCK, section: {key: value}}, source="ranges.toml")
    assert getattr(cfg.mission, key) == value


def test_the_spin_check_follows_the_sample_rate():
    # the least spin sampling is 2 samples per spin whatever the rate: at 32.5 Hz, spin_rpm = 975 gives
    # 32.5 * 60 / 975 = 2 (exact), 976 gives 1.998
    assert config_from_dict(_planck(spin_rpm=975.0)).scan.spin_rpm == 975.0
    with pytest.raises(ConfigError, match=r"'scan\.spin_rpm'.*976\.0.*at least 2 samples.*sample_rate_hz = 32\.5"):
        config_from_dict(_planck(spin_rpm=976.0))
