"""The ``[scan]`` section: the paper's ring scan or a Planck-like time line (degrees, days, s, Hz).

Detectors
---------
Both presets read ``detector_names`` and ``detector_psi_pol_deg``; the planck
preset also ``detector_theta_b_deg`` and ``detector_phi_b_deg`` (the paper
preset's detectors share its one beam centre, ``theta_b_deg`` / ``phi_b_deg``).
An empty list (the default) takes the preset's own default for that key
(:meth:`ScanConfig.detectors` gives the resolved table):

* paper: one detector, :data:`PAPER_DETECTOR` (psi_pol = 0: the paper's case);
* planck: the four 30 GHz LFI radiometers, :data:`PLANCK_DETECTORS`.

Sources of :data:`PLANCK_DETECTORS`: the Planck Level-S focal-plane database
(``fp_database.txt`` v6.1, M. Ashdown 2009, from Sandri & Villa,
PL-LFI-PST-TN-027 and TN-040), rows LFI-27M/S and LFI-28M/S: phi_uv = +-153.6074 deg,
theta_uv = 4.3466 deg, psi_uv = -+22.5 deg, psi_pol = 89.9, 0.2, -89.9, -0.2 deg.
Level-S builds a detector's frame from the line-of-sight frame (z along the line of
sight, x toward the spin axis, y along the scan) as a rotation by theta_uv about
(-sin phi_uv, cos phi_uv, 0) after a rotation by psi_uv about z, and measures
psi_pol in the frame before the rotation: exactly ``docs/conventions.md`` #5 and #15
with theta_B = theta_uv, phi_B = phi_uv (mod 360) and psi_pol (here) = psi_uv +
psi_pol (Level-S).  The in-flight focal plane (Planck 2013 results II, A&A 571, A2,
Table 5: theta_uv 4.34-4.37 deg, |phi_uv| 153.4-154.0 deg, |psi_uv| 22.3 deg,
psi_pol 0.0 / 89.7-90.3 deg) agrees within 0.03, 0.4, 0.2 and 0.4 deg.  The two
horns are mirror images about the telescope's symmetry plane, so the spin sense
only decides which of them is called 27.
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import ClassVar, NamedTuple

from .checks import (ConfigError, _REGION_NAME_RE, _as_float, _as_int, _as_str, _check_choice, _check_range,
                     _float_list, _set, _str_list)
from .choices import AXIS_MOTIONS, SCAN_PRESETS

__all__ = ["ScanConfig", "DetectorSpec", "PAPER_DETECTOR", "PLANCK_DETECTORS", "DETECTOR_KEYS"]


class DetectorSpec(NamedTuple):
    """One detector of a run, as configured (degrees)."""

    name: str
    theta_b_deg: float
    phi_b_deg: float
    psi_pol_deg: float


#: the paper preset's default: one detector at the paper's beam centre, psi_pol = 0
#: (its theta/phi are ``scan.theta_b_deg`` / ``phi_b_deg``; the values here are the defaults)
PAPER_DETECTOR = DetectorSpec("lfi30", 5.62, 126.03, 0.0)
#: the planck preset's default: the four 30 GHz LFI radiometers (module docstring for the source)
PLANCK_DETECTORS: tuple[DetectorSpec, ...] = (
    DetectorSpec("LFI27M", 4.3466, 153.6074, 67.4),    # psi_uv -22.5 + psi_pol 89.9
    DetectorSpec("LFI27S", 4.3466, 153.6074, -22.3),   # -22.5 + 0.2
    DetectorSpec("LFI28M", 4.3466, 206.3926, -67.4),   # phi_uv -153.6074; 22.5 - 89.9
    DetectorSpec("LFI28S", 4.3466, 206.3926, 22.3),    # 22.5 - 0.2
)
#: the ``[scan]`` keys that list the detectors, in :class:`DetectorSpec` order
DETECTOR_KEYS = ("detector_names", "detector_theta_b_deg", "detector_phi_b_deg", "detector_psi_pol_deg")
#: the planck preset's default before the polarized detectors (two horns, psi_pol 0), written into
#: every config.toml of that time: a paper-preset file that holds it is read as the paper's default
_LEGACY_PLANCK_LISTS = (("lfi30_a", "lfi30_b"), (5.62, 5.62), (126.03, 233.97), (0.0, 0.0))


@dataclass(frozen=True)
class ScanConfig:
    """Scanning strategy (paper Sect. 2, 2.1, or Planck-like); units in the key names (deg, days, s, Hz).

    Parameters
    ----------
    alpha_deg : float
        Angle between the spin axis and the telescope line of sight, degrees,
        ``0 < alpha_deg < 180``.  Paper: 80 (90 also studied).
    theta_b_deg : float
        Colatitude of the beam centre in the telescope frame, degrees,
        ``0 <= theta_b_deg < 90``.  Paper: 5.62.
    phi_b_deg : float
        Longitude of the beam centre in the telescope frame, degrees,
        ``0 <= phi_b_deg < 360``.  Paper: 126.03.
    n_spin : int
        Number of spin-axis positions (rings) in the mission, >= 1.  Paper: 180.
    n_samples : int
        Samples per ring (one per ``360/n_samples`` degrees of spin), >= 1.
        Paper: 180.
    lambda0_deg : float
        Ecliptic longitude of the first spin-axis position, degrees.
    precession_beta_deg : float
        Opening angle of the spin-axis precession cone about the anti-Sun
        direction, degrees, ``0 <= beta < 90``; 0 = no precession (paper).
    precession_period_days : float
        Precession period, days, > 0.
    mission_days : float
        Mission length, days, > 0.  Paper preset: ring ``i`` starts at
        ``t = i * mission_days / n_spin``.  Planck preset: rounded up to whole
        pointing periods.
    preset : str
        ``"paper"`` (the paper's 180 x 180 ring matrix; keys above) or
        ``"planck"`` (a realistic time line, :mod:`gsc_harmonic.scan.planck`,
        run by :func:`gsc_harmonic.pipeline.mission.run_mission`; keys below).
        ``lambda0_deg``, ``precession_*`` and ``mission_days`` serve both.
        A key of the other preset must keep its default (an error otherwise,
        so that a setting is never silently ignored).
    boresight_alpha_deg : float
        Planck preset: spin axis to line of sight, degrees, ``0 < . < 180``.
        Planck: 85.
    spin_rpm : float
        Planck preset: spin rate, revolutions per minute, > 0, with at least
        2 samples per spin (``sample_rate_hz * 60 / spin_rpm >= 2``).  Planck: 1.
    sample_rate_hz : float
        Planck preset: detector sampling frequency, Hz, > 0.  LFI 30 GHz: 32.5.
    pointing_period_s : float
        Planck preset: time the spin axis is held fixed, seconds, > 0 (1 h).
    spin_axis_rate_deg_per_day : float
        Planck preset: rate of the spin axis (anti-Sun longitude) along the
        ecliptic, degrees per day; default 360 / 365.25 (follows the Sun:
        2.4641 arcmin per 1-h period); 0 = fixed spin axis.
    axis_motion : str
        Planck preset: ``"stepped"`` (axis held per pointing period, evaluated at
        its start: Planck's re-pointings, and a stepped cycloid with precession)
        or ``"continuous"`` (moves every sample; disables ring-set reuse).
    detector_names : list of str
        Both presets: one label per detector (identifiers, unique).  Empty
        (default): the preset's own (module docstring): ``["lfi30"]`` for the
        paper preset, ``["LFI27M", "LFI27S", "LFI28M", "LFI28S"]`` for planck.
    detector_theta_b_deg, detector_phi_b_deg : list of float
        Planck preset: beam centre of each detector in the telescope frame,
        degrees (``0 <= theta < 90``, ``0 <= phi < 360``).  Empty (default):
        :data:`PLANCK_DETECTORS`.  The paper preset's detectors share
        ``theta_b_deg`` / ``phi_b_deg`` (these two must stay empty there).
    detector_psi_pol_deg : list of float
        Both presets: polarisation angle of each detector, degrees, the
        pattern's frame rotated about the beam axis from x_bf toward y_bf: the
        ducc0 psi of its pointing is the scan's psi + psi_pol
        (``docs/conventions.md`` #15).  Empty (default): 0 for the paper
        preset's one detector, :data:`PLANCK_DETECTORS` for planck.

    Every non-empty detector list must have as many entries as the resolved
    ``detector_names``.
    """

    _section: ClassVar[str] = "scan"

    alpha_deg: float = 80.0
    theta_b_deg: float = 5.62
    phi_b_deg: float = 126.03
    n_spin: int = 180
    n_samples: int = 180
    lambda0_deg: float = 0.0
    precession_beta_deg: float = 0.0
    precession_period_days: float = 182.625
    mission_days: float = 365.25
    preset: str = "paper"
    boresight_alpha_deg: float = 85.0
    spin_rpm: float = 1.0
    sample_rate_hz: float = 32.5
    pointing_period_s: float = 3600.0
    spin_axis_rate_deg_per_day: float = 360.0 / 365.25
    axis_motion: str = "stepped"
    detector_names: tuple[str, ...] = ()
    detector_theta_b_deg: tuple[float, ...] = ()
    detector_phi_b_deg: tuple[float, ...] = ()
    detector_psi_pol_deg: tuple[float, ...] = ()

    #: Keys that only the paper preset reads, and those only the planck preset reads.
    _PAPER_ONLY: ClassVar[tuple[str, ...]] = ("alpha_deg", "theta_b_deg", "phi_b_deg", "n_spin", "n_samples")
    _PLANCK_ONLY: ClassVar[tuple[str, ...]] = (
        "boresight_alpha_deg", "spin_rpm", "sample_rate_hz", "pointing_period_s", "spin_axis_rate_deg_per_day",
        "axis_motion", "detector_theta_b_deg", "detector_phi_b_deg")

    def __post_init__(self) -> None:
        self._check_paper_keys()
        self._check_planck_keys()
        self._check_detectors()
        self._check_other_preset()

    def _check_paper_keys(self) -> None:
        s = self._section
        for name in ("alpha_deg", "theta_b_deg", "phi_b_deg", "lambda0_deg",
                     "precession_beta_deg", "precession_period_days", "mission_days"):
            _set(self, name, _as_float(f"{s}.{name}", getattr(self, name)))
        for name in ("n_spin", "n_samples"):
            _set(self, name, _as_int(f"{s}.{name}", getattr(self, name)))
        _check_range(f"{s}.alpha_deg", self.alpha_deg, 0.0, 180.0, lo_open=True, hi_open=True)
        _check_range(f"{s}.theta_b_deg", self.theta_b_deg, 0.0, 90.0, hi_open=True)
        _check_range(f"{s}.phi_b_deg", self.phi_b_deg, 0.0, 360.0, hi_open=True)
        _check_range(f"{s}.n_spin", self.n_spin, 1)
        _check_range(f"{s}.n_samples", self.n_samples, 1)
        _check_range(f"{s}.precession_beta_deg", self.precession_beta_deg, 0.0, 90.0,
                     hi_open=True)
        _check_range(f"{s}.precession_period_days", self.precession_period_days, 0.0,
                     lo_open=True)
        _check_range(f"{s}.mission_days", self.mission_days, 0.0, lo_open=True)

    def _check_planck_keys(self) -> None:
        s = self._section
        for name in ("preset", "axis_motion"):
            _set(self, name, _as_str(f"{s}.{name}", getattr(self, name)))
        for name in ("boresight_alpha_deg", "spin_rpm", "sample_rate_hz", "pointing_period_s",
                     "spin_axis_rate_deg_per_day"):
            _set(self, name, _as_float(f"{s}.{name}", getattr(self, name)))
        _check_choice(f"{s}.preset", self.preset, SCAN_PRESETS)
        _check_choice(f"{s}.axis_motion", self.axis_motion, AXIS_MOTIONS)
        _check_range(f"{s}.boresight_alpha_deg", self.boresight_alpha_deg, 0.0, 180.0,
                     lo_open=True, hi_open=True)
        for name in ("spin_rpm", "sample_rate_hz", "pointing_period_s"):
            _check_range(f"{s}.{name}", getattr(self, name), 0.0, lo_open=True)
        if self.pointing_period_s * self.sample_rate_hz < 1.0:
            raise ConfigError("a pointing period must hold at least one sample "
                              f"(sample_rate_hz = {self.sample_rate_hz!r})",
                              key=f"{s}.pointing_period_s", value=self.pointing_period_s)
        if self.sample_rate_hz * 60.0 / self.spin_rpm < 2.0:  # one sample per spin sees one point of the circle
            raise ConfigError("a spin must hold at least 2 samples (sample_rate_hz >= 2 spin_rpm / 60, the "
                              f"Nyquist rate of the spin; sample_rate_hz = {self.sample_rate_hz!r})",
                              key=f"{s}.spin_rpm", value=self.spin_rpm)

    def _check_detectors(self) -> None:
        s = self._section
        _set(self, "detector_names", _str_list(f"{s}.detector_names", self.detector_names))
        for name in DETECTOR_KEYS[1:]:
            _set(self, name, _float_list(f"{s}.{name}", getattr(self, name)))
        if self.preset == "paper" and tuple(getattr(self, k) for k in DETECTOR_KEYS) == _LEGACY_PLANCK_LISTS:
            for name in DETECTOR_KEYS:  # an older config.toml: its lists were the planck default, unread
                _set(self, name, ())
        lists = self._detector_lists()
        names = list(lists["detector_names"])
        key = f"{s}.detector_names"
        for n in names:
            if not _REGION_NAME_RE.match(n):
                raise ConfigError(f"detector name {n!r} must be an identifier (letters, digits, underscore)",
                                  key=key, value=names)
        if len(set(names)) != len(names):
            raise ConfigError("detector names must be unique", key=key, value=names)
        default = f" (the {self.preset} preset's default)"
        for name in DETECTOR_KEYS[1:]:
            v = lists[name]
            if len(v) != len(names):
                entries = f"{len(v)} entr{'y' if len(v) == 1 else 'ies'}{'' if getattr(self, name) else default}"
                raise ConfigError(f"has {entries} but {key} has {len(names)}"
                                  f"{default if not self.detector_names else ''} {names}: give one per detector",
                                  key=f"{s}.{name}", value=list(v))
        for i, t in enumerate(self.detector_theta_b_deg):
            if not 0.0 <= t < 90.0:
                raise ConfigError(f"element {i} = {t!r} must satisfy 0 <= theta < 90",
                                  key=f"{s}.detector_theta_b_deg", value=list(self.detector_theta_b_deg))
        for i, p in enumerate(self.detector_phi_b_deg):
            if not 0.0 <= p < 360.0:
                raise ConfigError(f"element {i} = {p!r} must satisfy 0 <= phi < 360",
                                  key=f"{s}.detector_phi_b_deg", value=list(self.detector_phi_b_deg))

    def _detector_lists(self) -> dict[str, tuple]:
        """:data:`DETECTOR_KEYS` -> the list given, or the preset's default where it is empty."""
        if self.preset == "paper":
            names = self.detector_names or (PAPER_DETECTOR.name,)
            return {"detector_names": names, "detector_theta_b_deg": (self.theta_b_deg,) * len(names),
                    "detector_phi_b_deg": (self.phi_b_deg,) * len(names),
                    "detector_psi_pol_deg": self.detector_psi_pol_deg or (PAPER_DETECTOR.psi_pol_deg,)}
        return {k: getattr(self, k) or tuple(d[i] for d in PLANCK_DETECTORS) for i, k in enumerate(DETECTOR_KEYS)}

    def _check_other_preset(self) -> None:
        other = self._PLANCK_ONLY if self.preset == "paper" else self._PAPER_ONLY
        defaults = {f.name: f.default for f in dataclasses.fields(self)}
        for name in other:
            if getattr(self, name) != defaults[name]:
                hint = (" (the paper preset's detectors share scan.theta_b_deg and scan.phi_b_deg)"
                        if name in DETECTOR_KEYS else "")
                raise ConfigError(f"is not read by the {self.preset!r} preset (scan.preset){hint}; leave it at "
                                  f"its default {defaults[name]!r} or change scan.preset",
                                  key=f"{self._section}.{name}", value=getattr(self, name))

    def detectors(self) -> tuple[DetectorSpec, ...]:
        """The run's detectors, each empty list replaced by the preset's default (degrees).

        Returns
        -------
        tuple of DetectorSpec
            (name, theta_b_deg, phi_b_deg, psi_pol_deg) per detector, in order; the paper
            preset's share its beam centre (``theta_b_deg``, ``phi_b_deg``).
        """
        lists = self._detector_lists()
        return tuple(DetectorSpec(*row) for row in zip(*(lists[k] for k in DETECTOR_KEYS)))

    @property
    def spin_period_s(self) -> float:
        """Planck preset: seconds per spin, ``60 / spin_rpm``."""
        return 60.0 / self.spin_rpm

    @property
    def ring_duration_days(self) -> float:
        """Time the spin axis stays at one position, days (``mission_days / n_spin``)."""
        return self.mission_days / self.n_spin
