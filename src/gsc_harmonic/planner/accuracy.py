"""Accuracy model: the truncation error of a region's stream at a given (lmax, kmax).

Write the region's stream as ``G(R) = sum_{l,m,k} s_lm b*_lk D^l_mk(R) / N``
(N the whole pattern's integral).  Truncating at (L, K) drops the terms
``l > L`` (all k) and ``l <= L, |k| > K``; call the dropped beam power per l

    C_l(L, K) = sum_{k in cut(l)} |b_lk|^2      (both signs of k).

With ``S_l = sum_m |s_lm|^2`` of the sky (galactic, K), three numbers follow
(all divided by N and by the region's peak |G_r| on the scan):

* ``rms``: the error averaged over all orientations R (Wigner-D orthogonality),
  ``sqrt(sum_l S_l C_l / (2l + 1))``: exact for the mean square, whatever the sky.
* ``bound``: ``sum_l sqrt(S_l C_l)`` (Cauchy-Schwarz per l, D^l unitary): no
  sample can be off by more.  Pessimistic by 10-100x on the Galaxy.
* ``estimate`` (what the planner uses): the maximum over the sphere of the
  *proxy error map* ``sqrt(4 pi) sum_lm h_l s_lm Y_lm`` with
  ``h_l = sqrt(C_l / (2l + 1))``: the sky filtered by the dropped beam power.
  Its rms over the sphere equals ``rms`` exactly; its maximum carries the sky's
  anisotropy (the Galactic plane), which sets the worst samples.  It is exact
  for an axisymmetric, point-like error pattern and conservative for a spread
  one.  Measured on the paper's full scan (180 x 180 samples) at the chosen
  settings for 1e-3 it lies 1.15-1.73x above the real maximum error with the
  synthetic Galaxy at nside 64 (``tests/test_planner.py``) and 1.45-1.66x at
  nside 128, the default.  An error made of dropped
  |k| > 0 beam power can exceed it: the proxy map is an average over psi, and a
  k != 0 term peaks sqrt(2) above its psi-rms; the far region at nside 32
  (band limit 95, kmax ~28) measured 1.3-1.36x the estimate.

The spectra come from :func:`~gsc_harmonic.beams.expand.region_beam_alm` at a
generous (lmax_ref, kmax_ref) (default: the sky's own band limit and
min(lmax_ref, 256)) and the sky's a_lm at lmax_ref; beam power beyond kmax_ref
is not modelled.  The interpolation error adds ``max(epsilon, floor)``
relative to the peak (:data:`PRECISION_FLOOR`: 1e-4 for float32, whose
accuracy bottoms out near 1e-5..1e-4), conservative: ducc0 reaches far better
than epsilon in practice.  The planner's ``predicted_error`` is
``SAFETY x estimate + max(epsilon, floor)`` with :data:`SAFETY` = 1.5 (the
largest measured/estimate ratio seen was 1.36, above).
"""
from __future__ import annotations

import math
from collections.abc import Mapping

import healpy as hp
import numpy as np
from numpy.typing import NDArray

__all__ = ["PRECISION_FLOOR", "SAFETY", "AccuracyModel"]

#: Relative interpolation-error floor of each precision (float32 bottoms out near 1e-5..1e-4).
PRECISION_FLOOR: dict[str, float] = {"float64": 1e-12, "float32": 1e-4}
#: Margin on the proxy-map estimate when planning (measured max error / estimate: 0.58-1.36 on the paper scan).
SAFETY = 1.5


def _sky_power(alm: NDArray[np.complex128], lmax: int) -> NDArray[np.float64]:
    """S_l = sum_{m=-l..l} |a_lm|^2 of a real field (healpy layout, mmax = lmax)."""
    ls, ms = hp.Alm.getlm(lmax)
    return np.bincount(ls, weights=np.where(ms == 0, 1.0, 2.0) * np.abs(alm) ** 2, minlength=lmax + 1)


def _beam_power(blm: NDArray[np.complex128], lmax: int, kmax: int) -> NDArray[np.float64]:
    """P[l, k] = |b_lk|^2 (k = 0) or |b_lk|^2 + |b_l,-k|^2 = 2 |b_lk|^2 (k > 0), shape (lmax + 1, kmax + 1)."""
    ls, ms = hp.Alm.getlm(lmax, np.arange(blm.size))
    out = np.zeros((lmax + 1, kmax + 1))
    out[ls, ms] = np.where(ms == 0, 1.0, 2.0) * np.abs(blm) ** 2
    return out


class AccuracyModel:
    """Predicted truncation errors of one sky and a set of regions (see the module docstring).

    Every error the methods return is relative to the region's peak |G_r|
    (dimensionless); an error at (lmax, kmax) beyond (lmax_ref, kmax_ref) is
    clipped to the reference.

    Parameters
    ----------
    sky_alm : numpy.ndarray
        Sky a_lm (galactic, K) at ``lmax_ref`` (healpy layout).
    beam_alm : mapping name -> numpy.ndarray
        Each region's b_lk at (``lmax_ref``, ``kmax_ref``) (units of J sr).
    norm : float
        The whole pattern's integral (units of J sr).
    peaks : mapping name -> float
        Peak |G_r| (K) the errors are relative to.
    lmax_ref, kmax_ref : int
        Band limit and azimuthal band limit of ``sky_alm`` and ``beam_alm``.
    """

    def __init__(self, sky_alm: NDArray[np.complex128], beam_alm: Mapping[str, NDArray[np.complex128]],
                 norm: float, peaks: Mapping[str, float], lmax_ref: int, kmax_ref: int) -> None:
        self.lmax_ref, self.kmax_ref = int(lmax_ref), int(kmax_ref)
        self.sky_alm = np.asarray(sky_alm, dtype=np.complex128)
        self.norm = float(norm)
        self.peaks = {k: float(v) for k, v in peaks.items()}
        L = self.lmax_ref
        self.sky_power = _sky_power(self.sky_alm, L)
        ell = np.arange(L + 1)
        self._w = self.sky_power / (2 * ell + 1)
        self.nside_proxy = 1 << max(4, math.ceil(math.log2(max(L, 1))))
        self._tail: dict[str, NDArray] = {}
        self._total: dict[str, NDArray] = {}
        self._rms2: dict[str, NDArray] = {}
        self._bound: dict[str, NDArray] = {}
        for name, blm in beam_alm.items():
            p = _beam_power(np.asarray(blm), L, self.kmax_ref)
            tail = np.cumsum(p[:, ::-1], axis=1)[:, ::-1]          # sum_{k' >= k}
            tail = np.concatenate([tail[:, 1:], np.zeros((L + 1, 1))], axis=1)  # T[l, K] = sum_{k > K}
            total = p.sum(axis=1)
            self._tail[name], self._total[name] = tail, total
            above = np.concatenate([np.cumsum((self._w * total)[::-1])[::-1][1:], [0.0]])  # sum_{l > L}
            self._rms2[name] = np.cumsum(self._w[:, None] * tail, axis=0) + above[:, None]
            sq = np.sqrt(self.sky_power * total)
            above_b = np.concatenate([np.cumsum(sq[::-1])[::-1][1:], [0.0]])
            self._bound[name] = np.cumsum(np.sqrt(self.sky_power[:, None] * tail), axis=0) + above_b[:, None]

    @property
    def names(self) -> list[str]:
        """Region names the model holds, in the order given."""
        return list(self._tail)

    def _clip(self, lmax: int, kmax: int) -> tuple[int, int]:
        return min(int(lmax), self.lmax_ref), min(int(kmax), self.kmax_ref)

    def _scale(self, name: str) -> float:
        peak = self.peaks.get(name, 0.0)
        return 1.0 / (self.norm * peak) if peak > 0 else np.inf

    def rms_table(self, name: str) -> NDArray[np.float64]:
        """Orientation-averaged rms error / peak for every (L, K), shape (lmax_ref + 1, kmax_ref + 1)."""
        return np.sqrt(np.maximum(self._rms2[name], 0.0)) * self._scale(name)

    def rms(self, name: str, lmax: int, kmax: int) -> float:
        """Orientation-averaged rms truncation error / peak |G_r|."""
        L, K = self._clip(lmax, kmax)
        return float(self.rms_table(name)[L, K])

    def bound(self, name: str, lmax: int, kmax: int) -> float:
        """Rigorous bound (Cauchy-Schwarz per l) on the truncation error of any sample / peak |G_r|."""
        L, K = self._clip(lmax, kmax)
        return float(self._bound[name][L, K] * self._scale(name))

    def proxy_map(self, name: str, lmax: int, kmax: int) -> NDArray[np.float64]:
        """The proxy error map (K x J sr, RING at ``nside_proxy``): the sky filtered by sqrt(C_l / (2l + 1))."""
        L, K = self._clip(lmax, kmax)
        c = np.where(np.arange(self.lmax_ref + 1) <= L, self._tail[name][:, K], self._total[name])
        h = np.sqrt(4.0 * np.pi * c / (2 * np.arange(self.lmax_ref + 1) + 1))
        return hp.alm2map(hp.almxfl(self.sky_alm, h), self.nside_proxy, lmax=self.lmax_ref, pixwin=False)

    def estimate(self, name: str, lmax: int, kmax: int) -> float:
        """Predicted maximum truncation error / peak |G_r|: the maximum of the proxy error map."""
        L, K = self._clip(lmax, kmax)
        if self._rms2[name][L, K] <= 0.0:
            return 0.0
        return float(np.max(np.abs(self.proxy_map(name, L, K))) * self._scale(name))

