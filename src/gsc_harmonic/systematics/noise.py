"""Radiometer noise: white and 1/f streams, and their per-circle averages (paper Sect. 5.1).

Noise model
-----------
One radiometer's noise is a stationary Gaussian process with the **one-sided**
power spectral density (K^2/Hz)

    P(f) = 2 NET^2 [1 + (f / f_knee)^slope]            (slope < 0)
         = (2 sigma^2 / f_s) [1 + (f_knee / f)^gamma],  gamma = -slope,

where NET is the white-noise sensitivity in K sqrt(s) (the rms of the mean of
one second of data) and sigma = NET sqrt(f_s) the white rms of one sample at the
sampling rate f_s (Hz).  This is the form used by the Planck LFI noise
Monte Carlo (P(f) = (2 sigma^2/f_s)(f/f_knee)^slope for the 1/f part) and by
Maino et al. (1999, eq. 1: S(f) = a [1 + (f_k/f)^beta]).  Below a frequency
``f_min`` the 1/f part is held flat at its value at ``f_min`` (the process has a
finite variance; Delabrouille 1998 takes f_min ~ 1/T_mission).

Generators
----------
* :func:`white_noise` -- sigma * N(0, 1).
* :func:`one_over_f_noise` -- exact model spectrum by FFT filtering of white
  noise: the real DFT of a unit white sequence is multiplied by
  g(f_k) = sigma sqrt(1 + (f_knee / max(f_k, f_min))^gamma) and transformed
  back, so the periodogram 2 |X_k|^2 / (n f_s) has expectation P(f_k) exactly at
  every DFT frequency.  The series is periodic (circular) with period n / f_s.
* :class:`OneOverFStream` -- the 1/f part as a sum of discrete AR(1)
  (Ornstein-Uhlenbeck) processes, with log-spaced corner frequencies and
  non-negative weights fitted to the model spectrum (relative error stated by
  ``max_rel_error``).  It is generated chunk by chunk with a state, so a
  mission of any length is produced in bounded memory, and a gap of any length
  (a repointing) is bridged exactly by the OU transition law.
* :func:`circle_noise` -- the per-circle averaged noise of a scan (see there).

All randomness comes from an explicit :class:`numpy.random.Generator`; the same
seed gives the same stream.

Published values (30 GHz)
-------------------------
:data:`PLANCK_2015_30GHZ` -- Planck Collaboration II (2016), "Planck 2015
results. II. Low Frequency Instrument data processing", A&A 594, A2, as
summarised in Table 1 of the Planck Legacy Archive page "Summary LFI"
(which cites that paper): white noise level in timelines 148.1 uK_CMB sqrt(s),
f_knee = 114.1 mHz, 1/f slope = -0.92 ("values derived from fitting noise
spectra"; 28.4 GHz centre frequency).  The table does not say in so many words
whether 148.1 is per radiometer; it is the timeline level and is used here for
one radiometer (the table was read via the wiki, not the paper's own table).
The NET is converted to antenna temperature (this package works in K_RJ) with
dT_RJ/dT_CMB = x^2 e^x / (e^x - 1)^2, x = h nu / (k T_0), nu = 28.4 GHz,
T_0 = 2.7255 K (factor 0.979, :func:`gsc_harmonic.units.rj_over_cmb`): 145.0 uK_RJ sqrt(s).

:data:`PAPER_ERA` -- the design values of the paper's time.  Burigana et al.
(2001) Sect. 5.1 gives no number itself; it refers to Maino et al. (1999,
A&AS 140, 383), whose Sect. 2 quotes "typical values of the knee-frequency
f_k = 0.046 Hz ... at 30 GHz ... with a 20 K load" (from Mandolesi et al. 1998)
and uses beta = 1 ("the 1/f noise case"); both are used here.  The white
sensitivity that Maino et al. used could not be verified: NET = 232 uK_RJ
sqrt(s) per radiometer is the LFI *requirement* of Bersanelli et al. (2010,
A&A 520, A4, Table 1: 116 uK sqrt(s) per 30 GHz channel of four radiometers,
antenna temperature) scaled by sqrt(4); treat it as representative only.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, replace
from typing import Optional

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.optimize import nnls
from scipy.signal import lfilter

from ..models.instrument import LFI30
from ..units import rj_over_cmb

logger = logging.getLogger(__name__)

__all__ = [
    "RadiometerNoise", "PLANCK_2015_30GHZ", "PAPER_ERA",
    "white_noise", "one_over_f_noise", "OneOverFStream", "circle_noise",
]


@dataclass(frozen=True)
class RadiometerNoise:
    """Noise of one radiometer: white level, knee frequency and 1/f slope.

    The one-sided PSD is P(f) = 2 net^2 [1 + (f / f_knee)^slope] (K^2/Hz).

    Parameters
    ----------
    net : float
        White-noise sensitivity, K sqrt(s) (antenna temperature); the rms of
        one sample at rate f_s is net * sqrt(f_s).
    f_knee : float
        Knee frequency, Hz (>= 0; 0 means white noise only).
    slope : float
        Logarithmic slope of the 1/f part, in [-3, 0) (-1: pure 1/f).
    name : str
        Label for logs and reports.
    """

    net: float
    f_knee: float
    slope: float = -1.0
    name: str = ""

    def __post_init__(self) -> None:
        if not (np.isfinite(self.net) and self.net > 0.0):
            raise ValueError(f"RadiometerNoise.net = {self.net!r}: must be > 0 K sqrt(s)")
        if not (np.isfinite(self.f_knee) and self.f_knee >= 0.0):
            raise ValueError(f"RadiometerNoise.f_knee = {self.f_knee!r}: must be >= 0 Hz")
        if not (np.isfinite(self.slope) and -3.0 <= self.slope < 0.0):
            raise ValueError(f"RadiometerNoise.slope = {self.slope!r}: must be in [-3, 0)")

    @property
    def gamma(self) -> float:
        """Spectral index gamma = -slope of (f_knee / f)^gamma."""
        return -float(self.slope)

    @classmethod
    def from_sigma(cls, sigma: float, fsample: float, f_knee: float,
                   slope: float = -1.0, name: str = "") -> "RadiometerNoise":
        """Build from the white rms per sample at a sampling rate.

        Parameters
        ----------
        sigma : float
            White rms of one sample, K.
        fsample : float
            Sampling rate, Hz.
        f_knee, slope, name
            As in the class.
        """
        _check_positive(fsample, "fsample")
        return cls(net=float(sigma) / np.sqrt(fsample), f_knee=f_knee, slope=slope, name=name)

    def sigma(self, fsample: float) -> float:
        """White rms of one sample at ``fsample`` Hz, K (= net sqrt(fsample))."""
        _check_positive(fsample, "fsample")
        return float(self.net * np.sqrt(fsample))

    def white_only(self) -> "RadiometerNoise":
        """The same radiometer without 1/f noise (f_knee = 0)."""
        return replace(self, f_knee=0.0, name=(self.name + " white") if self.name else "white")

    def psd(self, f: ArrayLike, f_min: float = 0.0) -> NDArray[np.float64]:
        """One-sided power spectral density, K^2/Hz.

        Parameters
        ----------
        f : array_like
            Frequencies, Hz (>= 0).
        f_min : float
            Below this frequency (Hz) the 1/f part is flat at its value at
            ``f_min``; with 0 it diverges at f = 0.

        Returns
        -------
        ndarray
            2 net^2 [1 + (f_knee / max(f, f_min))^gamma].
        """
        f = np.asarray(f, dtype=np.float64)
        return 2.0 * self.net ** 2 * (1.0 + self._red(f, f_min))

    def _red(self, f: NDArray[np.float64], f_min: float) -> NDArray[np.float64]:
        """(f_knee / max(f, f_min))^gamma (dimensionless), 0 when f_knee = 0."""
        if self.f_knee == 0.0:
            return np.zeros_like(f)
        with np.errstate(divide="ignore"):
            return (self.f_knee / np.maximum(f, f_min)) ** self.gamma


PLANCK_2015_30GHZ = RadiometerNoise(
    net=148.1e-6 * float(rj_over_cmb(28.4)), f_knee=0.1141, slope=-0.92,
    name="Planck 2015 LFI 30 GHz",
)
"""Planck 2015 LFI 30 GHz in-flight values (see the module docstring)."""

PAPER_ERA = RadiometerNoise(net=LFI30.net_k_sqrt_s, f_knee=0.046, slope=-1.0, name="paper era 30 GHz")
"""Design values of the paper's time: Maino et al. (1999) f_k, beta (see module docstring)."""


def _check_positive(value: float, name: str) -> None:
    if not (np.isfinite(value) and value > 0):
        raise ValueError(f"{name} = {value!r}: must be finite and > 0")


def _check_count(n: int, name: str) -> int:
    if isinstance(n, bool) or int(n) != n or n < 1:
        raise ValueError(f"{name} = {n!r}: must be an integer >= 1")
    return int(n)


def white_noise(n: int, sigma: float, rng: np.random.Generator) -> NDArray[np.float64]:
    """Gaussian white noise.

    Parameters
    ----------
    n : int
        Number of samples.
    sigma : float
        Rms per sample, K (>= 0).
    rng : numpy.random.Generator
        Source of randomness.

    Returns
    -------
    ndarray of float64, shape (n,)
        sigma * N(0, 1) samples, K.
    """
    n = _check_count(n, "n")
    if not (np.isfinite(sigma) and sigma >= 0):
        raise ValueError(f"sigma = {sigma!r}: must be finite and >= 0")
    return sigma * rng.standard_normal(n)


def one_over_f_noise(n: int, fsample: float, noise: RadiometerNoise, rng: np.random.Generator,
                     *, f_min: Optional[float] = None) -> NDArray[np.float64]:
    """White + 1/f noise with the exact model spectrum, by FFT filtering.

    Parameters
    ----------
    n : int
        Number of samples.
    fsample : float
        Sampling rate, Hz.
    noise : RadiometerNoise
        The noise model.
    rng : numpy.random.Generator
        Source of randomness (n standard normals are drawn).
    f_min : float, optional
        Frequency (Hz) below which the 1/f part is flat; default the lowest
        non-zero DFT frequency fsample / n (it sets the power of the mean).

    Returns
    -------
    ndarray of float64, shape (n,)
        Noise, K.  Its real DFT X_k satisfies E[2 |X_k|^2 / (n fsample)] =
        ``noise.psd(f_k, f_min)`` for 0 < f_k < fsample / 2 (one-sided PSD,
        K^2/Hz); the white part has rms sigma = net sqrt(fsample) per sample.
        The series is periodic with period n / fsample (circular filtering).
    """
    n = _check_count(n, "n")
    _check_positive(fsample, "fsample")
    f_lo = fsample / n if f_min is None else float(f_min)
    _check_positive(f_lo, "f_min")
    w = rng.standard_normal(n)
    sigma = noise.sigma(fsample)
    if noise.f_knee == 0.0:
        return sigma * w
    freqs = np.fft.rfftfreq(n, d=1.0 / fsample)
    gain = sigma * np.sqrt(1.0 + noise._red(freqs, f_lo))
    return np.fft.irfft(np.fft.rfft(w) * gain, n=n)


class OneOverFStream:
    """Streaming 1/f noise: a fitted bank of AR(1) processes with state.

    The 1/f part of the model, (2 sigma^2/f_s)(f_knee / max(f, f_min))^gamma,
    is approximated by sum_k of independent discrete AR(1) processes
    y_n = phi_k y_{n-1} + sqrt(v_k (1 - phi_k^2)) xi_n, phi_k = exp(-2 pi f_k / f_s),
    whose one-sided spectrum is (2 v_k / f_s)(1 - phi_k^2)/|1 - phi_k e^{-i w}|^2,
    w = 2 pi f / f_s.  The corners f_k are log-spaced (``poles_per_decade``) from
    f_min / 3 to f_s; the variances v_k >= 0 are a non-negative least-squares
    fit on a log grid from f_min / 30 to f_s / 2, the error weighted by the
    total (white + 1/f) model.  :attr:`max_rel_error` is the worst error of the
    bank's spectrum relative to the total model PSD on [10 f_min, f_s / 2]
    (about 1 % for slopes -0.5 to -1 at 4 poles per decade).  Within a decade
    of f_min the bank rounds off the model's sharp corner (errors up to ~12 %
    for slope -1, ~25 % for slope -1.7, largest at ~f_min).
    The white part is *not* included (add it separately: it is independent).
    Cost: one :func:`scipy.signal.lfilter` pass over the samples per pole (35 poles
    for f_min = 1/yr at 3 Hz).

    Parameters
    ----------
    noise : RadiometerNoise
        The noise model (its f_knee must be > 0).
    fsample : float
        Sampling rate, Hz.
    f_min : float
        Frequency (Hz) below which the 1/f part is flat; below f_s / 20, so that the
        band [10 f_min, f_s / 2] of :attr:`max_rel_error` is not empty.
    rng : numpy.random.Generator
        Source of randomness; the initial state is drawn from the stationary law.
    poles_per_decade : int
        AR(1) components per decade of frequency.
    """

    def __init__(self, noise: RadiometerNoise, fsample: float, f_min: float,
                 rng: np.random.Generator, poles_per_decade: int = 4) -> None:
        _check_positive(fsample, "fsample")
        _check_positive(f_min, "f_min")
        if noise.f_knee <= 0.0:
            raise ValueError("OneOverFStream needs noise.f_knee > 0")
        if f_min >= 0.5 * fsample:
            raise ValueError(f"f_min = {f_min} Hz must be below the Nyquist frequency {0.5 * fsample} Hz")
        if 10.0 * f_min >= 0.5 * fsample:  # max_rel_error's band [10 f_min, f_s / 2] would be empty
            raise ValueError(f"f_min = {f_min} Hz: the bank is checked on [10 f_min, f_s / 2], which needs "
                             f"f_min < f_s / 20 = {fsample / 20.0} Hz")
        self.noise = noise
        self.fsample = float(fsample)
        self.f_min = float(f_min)
        self._rng = rng
        ppd = _check_count(poles_per_decade, "poles_per_decade")
        n_poles = int(np.ceil(ppd * np.log10(3.0 * fsample / f_min))) + 1
        self.corners = np.logspace(np.log10(f_min / 3.0), np.log10(fsample), n_poles)
        a = 2.0 * np.pi * self.corners / self.fsample
        self.phi = np.exp(-a)
        self._one_minus_phi2 = -np.expm1(-2.0 * a)
        grid = np.logspace(np.log10(f_min / 30.0), np.log10(0.5 * fsample), 40 * n_poles)
        sigma2 = noise.sigma(fsample) ** 2
        target = sigma2 * noise._red(grid, f_min)      # 1/f part, per-sample units (K^2)
        total = target + sigma2                        # white + 1/f
        basis = self._unit_spectra(grid)               # (n_grid, n_poles)
        var, _ = nnls(basis / total[:, None], target / total, maxiter=50 * n_poles)
        self.var = var
        band = grid >= 10.0 * f_min
        self.max_rel_error = float(np.max(np.abs(basis[band] @ var - target[band]) / total[band]))
        self._state = np.sqrt(var) * rng.standard_normal(var.size)
        logger.debug("OneOverFStream: %d AR(1) poles from %.3g to %.3g Hz, max relative PSD error %.2g",
                     n_poles, self.corners[0], self.corners[-1], self.max_rel_error)

    def _unit_spectra(self, f: NDArray[np.float64]) -> NDArray[np.float64]:
        """Spectra (per-sample units, K^2 per unit variance) of each unit-variance AR(1)."""
        w = 2.0 * np.pi * np.asarray(f, dtype=np.float64)[:, None] / self.fsample
        a = 2.0 * np.pi * self.corners[None, :] / self.fsample
        den = np.expm1(-a) ** 2 + 4.0 * np.exp(-a) * np.sin(0.5 * w) ** 2
        return self._one_minus_phi2[None, :] / den

    def psd(self, f: ArrayLike) -> NDArray[np.float64]:
        """One-sided PSD of the bank (1/f part only), K^2/Hz."""
        return (2.0 / self.fsample) * self._unit_spectra(np.atleast_1d(f)) @ self.var

    def autocovariance(self, lags: ArrayLike) -> NDArray[np.float64]:
        """Autocovariance of the bank at integer sample lags, K^2."""
        lags = np.abs(np.asarray(lags, dtype=np.float64))
        return np.sum(self.var * self.phi ** lags[..., None], axis=-1)

    def generate(self, n: int) -> NDArray[np.float64]:
        """Next ``n`` samples of the stream (K), continuing from the current state."""
        n = _check_count(n, "n")
        out = np.zeros(n)
        for k in range(self.var.size):
            if self.var[k] == 0.0:
                continue
            xi = self._rng.standard_normal(n)
            b = [np.sqrt(self.var[k] * self._one_minus_phi2[k])]
            y, _ = lfilter(b, [1.0, -self.phi[k]], xi, zi=[self.phi[k] * self._state[k]])
            self._state[k] = y[-1]
            out += y
        return out

    def skip(self, dt: float) -> None:
        """Advance the state by ``dt`` seconds without producing samples (exact OU law).

        ``dt`` is measured from the last generated sample to the sample before
        the next one, i.e. ``skip(m / fsample)`` is the same in law as
        generating and discarding m samples.
        """
        if not (np.isfinite(dt) and dt >= 0):
            raise ValueError(f"dt = {dt!r}: must be >= 0 s")
        decay = self.phi ** (dt * self.fsample)
        self._state = (decay * self._state
                       + np.sqrt(self.var * -np.expm1(2.0 * np.log(np.maximum(decay, 1e-300))))
                       * self._rng.standard_normal(self.var.size))


def _spins_per_dwell(dwell_s: float, spin_period_s: float) -> int:
    ratio = dwell_s / spin_period_s
    n = int(round(ratio))
    if n < 1 or abs(ratio - n) > 1e-6 * max(1.0, ratio):
        raise ValueError(f"dwell_s / spin_period_s = {ratio!r}: must be a whole number of spins >= 1")
    return n


def circle_noise(n_spin: int, n_samples: int, spin_period_s: float, dwell_s: float,
                 noise: RadiometerNoise, rng: np.random.Generator, *,
                 ring_spacing_s: Optional[float] = None, f_min: Optional[float] = None,
                 method: str = "auto", max_fft_samples: int = 2 ** 23,
                 chunk_samples: int = 2 ** 20, poles_per_decade: int = 4) -> NDArray[np.float64]:
    """Per-circle averaged noise of a scan, generated on its real time axis.

    Ring i (one spin-axis position) starts at t_i = i * ring_spacing_s and is
    observed for ``dwell_s`` = n_spins spin periods; sample j of spin k is at
    t_i + k * spin_period_s + j * spin_period_s / n_samples, so the sampling
    rate is f_s = n_samples / spin_period_s and the stream is continuous inside
    a ring.  The output for (i, j) is the mean over the n_spins spins of ring i
    of the samples at phase j -- the paper's simplified scan, where a circle's
    data are binned and averaged.  White noise thus has rms sigma / sqrt(n_spins)
    per circle sample; 1/f noise slower than the dwell time survives the average
    as a per-ring offset and drift, faster 1/f is averaged down like white noise.

    Parameters
    ----------
    n_spin : int
        Number of rings (spin-axis positions).
    n_samples : int
        Samples per circle.
    spin_period_s : float
        Spin period, s (60 s for 1 rpm).
    dwell_s : float
        Time each ring is observed, s; a whole number of spin periods.
    noise : RadiometerNoise
        Noise model.
    rng : numpy.random.Generator
        Source of randomness.
    ring_spacing_s : float, optional
        Time between ring starts, s (>= dwell_s; default dwell_s, no gaps).
        For a :class:`~gsc_harmonic.scan.paper.ScanGeometry` it is
        mission_duration / n_spin.  The 1/f process runs on through the gaps.
    f_min : float, optional
        Frequency (Hz) below which the 1/f part is flat; default 1 / (time from
        the first ring's start to the last ring's end).
    method : {"auto", "fft", "stream"}
        "fft": the whole timeline (gaps included, gap lengths rounded to whole
        samples) is generated at once by :func:`one_over_f_noise` on a grid
        padded to twice its length (to remove the circular wrap-around), then
        averaged -- the exact model spectrum, memory O(timeline).
        "stream": white part drawn directly per circle (exact: mean of n_spins
        independent samples), 1/f part from a :class:`OneOverFStream` ring by
        ring, in chunks of at most ``chunk_samples`` samples (whole spins),
        gaps bridged exactly -- memory O(chunk_samples).
        "auto": "fft" when the padded timeline has at most ``max_fft_samples``
        samples, else "stream".
    max_fft_samples, chunk_samples : int
        Memory bounds, samples.
    poles_per_decade : int
        Resolution of the "stream" AR(1) bank.

    Returns
    -------
    ndarray of float64, shape (n_spin, n_samples)
        Per-circle averaged noise, K.
    """
    n_spin = _check_count(n_spin, "n_spin")
    n_samples = _check_count(n_samples, "n_samples")
    _check_positive(spin_period_s, "spin_period_s")
    _check_positive(dwell_s, "dwell_s")
    n_spins = _spins_per_dwell(dwell_s, spin_period_s)
    spacing = float(dwell_s if ring_spacing_s is None else ring_spacing_s)
    if not (np.isfinite(spacing) and spacing >= dwell_s * (1.0 - 1e-12)):
        raise ValueError(f"ring_spacing_s = {ring_spacing_s!r}: must be >= dwell_s = {dwell_s}")
    fs = n_samples / spin_period_s
    duration = (n_spin - 1) * spacing + dwell_s
    f_lo = 1.0 / duration if f_min is None else float(f_min)
    _check_positive(f_lo, "f_min")
    per_ring = n_spins * n_samples
    gap = max(int(round((spacing - dwell_s) * fs)), 0)
    n_line = n_spin * per_ring + (n_spin - 1) * gap
    if method == "auto":
        method = "fft" if 2 * n_line <= max_fft_samples else "stream"
    logger.debug("circle_noise: %d rings x %d spins x %d samples (%s), f_s = %.4g Hz, f_min = %.3g Hz",
                 n_spin, n_spins, n_samples, method, fs, f_lo)
    if method == "fft":
        line = one_over_f_noise(2 * n_line, fs, noise, rng, f_min=f_lo)[:n_line]
        starts = np.arange(n_spin) * (per_ring + gap)
        idx = starts[:, None] + np.arange(per_ring)[None, :]
        return line[idx].reshape(n_spin, n_spins, n_samples).mean(axis=1)
    if method != "stream":
        raise ValueError(f"method = {method!r}: must be 'auto', 'fft' or 'stream'")
    out = noise.sigma(fs) / np.sqrt(n_spins) * rng.standard_normal((n_spin, n_samples))
    if noise.f_knee == 0.0:
        return out
    stream = OneOverFStream(noise, fs, f_lo, rng, poles_per_decade=poles_per_decade)
    spins_per_chunk = max(1, _check_count(chunk_samples, "chunk_samples") // n_samples)
    gap_s = spacing - dwell_s
    for i in range(n_spin):
        if i > 0 and gap_s > 0.0:
            stream.skip(gap_s)
        acc = np.zeros(n_samples)
        done = 0
        while done < n_spins:
            m = min(spins_per_chunk, n_spins - done)
            acc += stream.generate(m * n_samples).reshape(m, n_samples).sum(axis=0)
            done += m
        out[i] += acc / n_spins
    return out
