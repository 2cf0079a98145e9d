"""The paper's headline numbers (Burigana et al. 2001 Sects. 2.3, 4, 6) measured on our runs.

:func:`paper_comparison` takes the products of runs at alpha = 80 and 90 deg and
returns rows (quantity, paper's value, ours, verdict, why); :func:`estimate_inputs`
measures on our sky map what the order-of-magnitude estimates of Sect. 2.3 need,
and :func:`simple_estimates` redoes those estimates from our pattern fractions and
these measured inputs.  Used by ``validate/reproduce_paper.py`` and the tests; the
resulting tables are in docs/reproduction.md.

Verdicts
--------
A paper value quoted as "~X" or "about X" agrees when ours lies within a factor
:data:`AGREE_FACTOR` = sqrt(2) of X: any factor-2 error in our number then leaves
the window.  A stated inequality or range is checked as stated.  A row that does
not agree says "differs", and its note gives the numbers that show why.
"""
from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Protocol

import healpy as hp
import numpy as np
from numpy.typing import NDArray

from ..models.instrument import LFI30
from ..sky.base import Sky
from .fourier import circle_modes, lfi_reference_modes
from .gsc_spectra import map_spectra
from .rings import gsc_stream, representative_rings
from .spectra import observed

__all__ = [
    "AGREE_FACTOR",
    "BAND_1P2_5_DEG2",
    "Row",
    "RunProducts",
    "crossing",
    "estimate_inputs",
    "format_rows",
    "level_above_area",
    "noise_above_from",
    "paper_comparison",
    "ratio_at",
    "simple_estimates",
]

#: Agreement window for a paper value "~X": X / sqrt(2) <= ours <= sqrt(2) X (a factor-2 error always leaves it).
AGREE_FACTOR = math.sqrt(2.0)

#: Solid angle of the 1.2-5 deg band about the beam centre, deg^2 (2 pi (cos 1.2 deg - cos 5 deg) sr = 74.0 deg^2):
#: the area of the paper's "~73 deg^2 with T_a > 1.5 mK" (Sect. 2.3).
BAND_1P2_5_DEG2 = 2.0 * math.pi * (math.cos(math.radians(1.2)) - math.cos(math.radians(5.0))) * math.degrees(1.0) ** 2


class RunProducts(Protocol):
    """What :func:`paper_comparison` reads from a run (:class:`gsc_harmonic.pipeline.paper_run.Products` has it).

    Stated here rather than imported: the analysis stage does not import the pipeline that runs it.
    """

    @property
    def signals(self) -> Mapping[str, NDArray[np.float64]]:
        """Region name -> stream (n_spin, n_samples), K."""

    @property
    def maps(self) -> Mapping[str, NDArray[np.float64]]:
        """Region name -> co-added RING map, K (UNSEEN where unobserved)."""

    @property
    def nside(self) -> int:
        """nside of ``maps``."""


@dataclass
class Row:
    """One line of a comparison: the paper's statement, our number, agree or not, and why."""

    quantity: str
    paper: str
    ours: float | None
    unit: str
    agree: bool
    note: str = ""


def crossing(x: NDArray, a: NDArray, b: NDArray, *, start: int = 1) -> float | None:
    """First x (from index ``start``) where curve a falls below curve b (linear interpolation); None if never."""
    d = np.log(np.maximum(a[start:], 1e-300)) - np.log(np.maximum(b[start:], 1e-300))
    xs = np.asarray(x[start:], dtype=np.float64)
    below = np.flatnonzero(d < 0)
    if below.size == 0:
        return None
    i = int(below[0])
    if i == 0:
        return float(xs[0])
    f = d[i - 1] / (d[i - 1] - d[i])
    return float(xs[i - 1] + f * (xs[i] - xs[i - 1]))


def noise_above_from(signal: NDArray, noise: NDArray, *, m_min: int = 1) -> int:
    """Smallest m0 >= m_min from which ``noise[m] > signal[m]`` at every m >= m0 (arrays indexed by m)."""
    above = np.flatnonzero(np.asarray(signal)[m_min:] >= np.asarray(noise)[m_min:])
    return m_min if above.size == 0 else int(above[-1]) + m_min + 1


def ratio_at(x: NDArray, a: NDArray, b: NDArray, x0: float) -> float:
    """a/b at x0 (geometric interpolation between neighbours)."""
    return float(np.exp(np.interp(x0, x, np.log(np.maximum(a, 1e-300)) - np.log(np.maximum(b, 1e-300)))))


def _within_factor(x: float | None, ref: float, factor: float = AGREE_FACTOR) -> bool:
    return x is not None and ref / factor <= x <= ref * factor


def _fourier_rows(gsc: NDArray[np.float64]) -> list[Row]:
    """Sect. 4.1: Fourier modes (eq. 1) of the GSC stream of the paper's three circles against white noise."""
    rows = []
    rings = representative_rings(gsc.shape[0])
    a_m, _ = circle_modes(gsc[rings])
    a_med = np.median(a_m, axis=0)
    for n_rec in (1, 4):
        noise = lfi_reference_modes(gsc.shape[1], n_rec)
        label = f"{n_rec} receiver" + ("s" if n_rec > 1 else "")
        m0 = noise_above_from(a_med, noise)
        low = ", ".join(f"{a_med[m] / noise[m]:.2f}" for m in (1, 2, 3))
        rows.append(Row(f"Fourier: white noise ({label}) above GSC at every m >=", "m ~ 3 (\"practically all m >~ 3\")",
                        m0, "", 2 <= m0 <= 4, f"GSC / noise at m = 1, 2, 3: {low} (median of the three circles)"))
        r10 = float(np.median(noise[8:13] / a_med[8:13]))
        rows.append(Row(f"Fourier: white noise ({label}) / GSC at m ~ 10 (amplitude)", "~10", r10, "",
                        _within_factor(r10, 10.0), "median over m = 8-12 of the median circle"))
    return rows


def _alpha_row(p80: RunProducts, p90: RunProducts, gsc_peak: float, far_peak: float, far: str) -> Row:
    """alpha = 90 vs 80 deg (Sect. 4): the peaks, and how much the far map changes pixel by pixel."""
    g90 = float(np.max(gsc_stream(p90.signals))) * 1e6
    f90 = float(np.max(p90.signals[far])) * 1e6
    d = max(abs(g90 - gsc_peak) / gsc_peak, abs(f90 - far_peak) / far_peak)
    m80, m90 = p80.maps[far], p90.maps[far]
    both = observed(m80) & observed(m90)
    pix = float(np.sqrt(np.mean((m90[both] - m80[both]) ** 2)) / np.sqrt(np.mean(m80[both] ** 2)))
    return Row("alpha = 90 vs 80 deg: largest relative change of the GSC and far peaks", "no significant change",
               d, "", d < 0.1, f"alpha=90: GSC {g90:.1f}, far {f90:.2f} muK; the far maps differ by {pix:.1%} rms "
               f"pixel by pixel")


def paper_comparison(p80: RunProducts, p90: RunProducts | None = None, *, b_min_deg: float = 30.0) -> list[Row]:
    """Rows comparing our runs with the paper's results (the first table of docs/reproduction.md).

    Parameters
    ----------
    p80, p90 : RunProducts
        Runs at alpha = 80 deg and (optional) 90 deg; regions main, [intermediate,] far in that order.
    b_min_deg : float
        Galactic cut of the high-latitude rows, degrees.
    """
    rows: list[Row] = []
    sig = p80.signals
    names = list(sig)
    main, far = names[0], names[-1]
    inter = names[1] if len(names) > 2 else None
    gsc = gsc_stream(sig)
    i_peak = np.unravel_index(np.argmax(gsc), gsc.shape)
    gsc_peak = float(gsc[i_peak]) * 1e6
    rows.append(Row("GSC peak (intermediate + far stream)", "~15 muK", gsc_peak, "muK", _within_factor(gsc_peak, 15.0)))
    if inter is not None:
        share = float(sig[inter][i_peak] / gsc[i_peak])
        rows.append(Row("share of 1.2-5 deg in the GSC peak", "mostly from 1.2-5 deg", share, "", share > 0.5))
    far_peak = float(np.max(sig[far])) * 1e6
    rows.append(Row("far-pattern peak", "~4 muK", far_peak, "muK", _within_factor(far_peak, 4.0)))

    nside = p80.nside
    seen = observed(p80.maps[main])
    _, lat = hp.pix2ang(nside, np.arange(hp.nside2npix(nside)), lonlat=True)
    high = seen & (np.abs(lat) >= b_min_deg)
    if inter is not None:
        frac_far = float(np.mean(p80.maps[far][high] > p80.maps[inter][high]))
        rows.append(Row(f"pixels at |b| >= {b_min_deg:g} deg where far > intermediate", "far dominates", frac_far,
                        "", frac_far > 0.5))
    gsc_map = np.sum([p80.maps[n] for n in names[1:]], axis=0)
    sigma_pix = LFI30.sigma_fwhm_pixel(1)
    typical = float(np.median(gsc_map[seen]) / sigma_pix)
    rows.append(Row("typical (median) GSC / white-noise sensitivity per FWHM pixel (1 receiver, 1 yr)",
                    "< 0.5", typical, "", typical < 0.5, f"sigma_pix = {sigma_pix * 1e6:.1f} muK"))
    rows.extend(_fourier_rows(gsc))

    sp = map_spectra(p80.maps, b_min_deg=b_min_deg)
    ell = sp.ell.astype(float)
    g = sp.spectra["GSC"]
    wn = sp.references["white noise, 1 receiver"]
    l_cross = crossing(ell, g, wn, start=2)
    rows.append(Row("C_l: GSC above white noise (1 receiver) up to l =", "l <~ 5 (abstract: <~ 10)", l_cross, "",
                    l_cross is not None and 5.0 <= l_cross <= 10.0, "window 5 <= l <= 10: the two values the paper gives"))
    r50 = float(np.median(g[45:56] / wn[45:56]))  # delta T ratio (the spectra are delta T_l)
    rows.append(Row("C_l: GSC / white noise at l ~ 50", "< ~1/10 (power)", r50 ** 2, "(power)", r50 ** 2 < 0.1,
                    f"delta T ratio {r50:.3f}"))
    r_cmb = float(np.max(g[2:100] / sp.cmb[2:100]))
    rows.append(Row("C_l: max over l < 100 of GSC / CMB (delta T)", "below CMB by > 10x", r_cmb, "",
                    r_cmb ** 2 < 0.1, "factor 10 read as power: delta T ratio < 0.32"))
    if p90 is not None:
        rows.append(_alpha_row(p80, p90, gsc_peak, far_peak, far))
    return rows


def level_above_area(sky_map: NDArray[np.float64], area_deg2: float) -> float:
    """The sky level exceeded over ``area_deg2``: the map sorted from its brightest pixel, read at that area (K)."""
    m = np.sort(np.asarray(sky_map, dtype=np.float64))[::-1]
    pix_deg2 = 4.0 * math.pi * math.degrees(1.0) ** 2 / m.size
    n = round(float(area_deg2) / pix_deg2)
    if not 1 <= n <= m.size:
        raise ValueError(f"level_above_area: area {area_deg2!r} deg^2 is not within one pixel and the whole sky")
    return float(m[n - 1])


def estimate_inputs(sky: Sky | NDArray[np.float64], nside: int | None = None) -> dict[str, float]:
    """The sky statistics Sect. 2.3's estimates use, measured on our map (K, deg^2).

    Parameters
    ----------
    sky : Sky or numpy.ndarray
        The run's sky, or its RING map in K.
    nside : int, optional
        For a Sky: the nside at which to synthesise it (default its native nside, or
        ``(lmax_native + 1) // 3`` rounded down to a power of 2).

    Returns
    -------
    dict
        ``min_K``, ``median_K``, ``mean_K``, ``max_K``; ``high_K``, the level exceeded over
        ``high_area_deg2`` = :data:`BAND_1P2_5_DEG2` (the paper's 1.5 mK on ~73 deg^2);
        ``annulus_at_max_K``, the mean sky in the 1.2-5 deg annulus about the map's brightest pixel.
    """
    if isinstance(sky, Sky):
        if nside is None:
            nside = sky.nside_native or max(1, (sky.lmax_native + 1) // 3)
            nside = 1 << int(np.floor(np.log2(nside)))
        m = sky.map(int(nside))
    else:
        m = np.asarray(sky, dtype=np.float64)
    if m.ndim != 1 or not hp.isnpixok(m.size):
        raise ValueError(f"estimate_inputs: {m.size} pixels is not 12*nside**2")
    ns = hp.npix2nside(m.size)
    centre = hp.pix2vec(ns, int(np.argmax(m)))
    outer = hp.query_disc(ns, centre, math.radians(5.0))
    inner = hp.query_disc(ns, centre, math.radians(1.2))
    ring = np.setdiff1d(outer, inner)
    return {"min_K": float(m.min()), "median_K": float(np.median(m)), "mean_K": float(m.mean()),
            "max_K": float(m.max()), "high_K": level_above_area(m, BAND_1P2_5_DEG2),
            "high_area_deg2": BAND_1P2_5_DEG2, "annulus_at_max_K": float(np.mean(m[ring]))}


def simple_estimates(fractions: Mapping[str, float], inputs: Mapping[str, float],
                     simulated: Mapping[str, NDArray[np.float64]] | None = None) -> list[Row]:
    """Sect. 2.3's order-of-magnitude estimates: our pattern fractions times our sky's measured levels.

    The paper's numbers are its fractions times its map's statistics: 0.6 % x 1.5 mK ~ 10 muK
    (1.2-5 deg), 0.1-0.2 % x 1.5 mK ~ 2 muK (2a on high-signal regions), 2a plus "similar
    contributions" from the features at tens of degrees ~ a few muK (Sect. 4: ~4 muK), and
    1 % x 0.05 mK ~ 0.5 muK (the far pattern on low-signal regions).  Here the same products
    with our fractions and the levels of :func:`estimate_inputs` (the 1.5 mK is the level
    exceeded over the 1.2-5 deg band's 74 deg^2, the paper's "~73 deg^2 with T_a > 1.5 mK").

    Parameters
    ----------
    fractions : mapping
        Region name -> fraction of the whole pattern's integral (``intermediate``, ``far``), and
        optionally ``"2a"`` (the 2a window's fraction); without it the 2a rows are left out.
    inputs : mapping
        :func:`estimate_inputs` of the run's sky.
    simulated : mapping, optional
        The run's streams (region name -> K); their peaks are quoted in the notes.
    """
    rows = []
    t_high = float(inputs["high_K"])
    sim = {} if simulated is None else {k: float(np.max(v)) * 1e6 for k, v in simulated.items()}
    f_int = float(fractions["intermediate"])
    est_int = f_int * t_high * 1e6
    note = (f"T_high = {t_high * 1e3:.2f} mK over {inputs['high_area_deg2']:.0f} deg^2; the 1.2-5 deg annulus about the "
            f"sky maximum averages {inputs['annulus_at_max_K'] * 1e3:.2f} mK ({f_int * inputs['annulus_at_max_K'] * 1e6:.1f} muK)")
    if "intermediate" in sim:
        note += f"; simulated peak {sim['intermediate']:.1f} muK"
    rows.append(Row("estimate: 1.2-5 deg peak, f(1.2-5) x T_high", "~10 muK (0.6 % x 1.5 mK)", est_int, "muK",
                    _within_factor(est_int, 10.0), note))
    if "2a" in fractions:
        f2a = float(fractions["2a"])
        est_2a = f2a * t_high * 1e6
        rows.append(Row("estimate: 2a spillover on high-signal regions, f(2a) x T_high", "~2 muK (0.1-0.2 % x 1.5 mK)",
                        est_2a, "muK", _within_factor(est_2a, 2.0), f"f(2a) = {f2a:.2%}"))
        est_far = 2.0 * est_2a
        note = "2a plus as much from the features at tens of degrees"
        if "far" in sim:
            note += f"; simulated far peak {sim['far']:.2f} muK"
        rows.append(Row("estimate: far-pattern peak, 2 f(2a) x T_high", "few muK (Sect. 4: ~4 muK)", est_far, "muK",
                        _within_factor(est_far, 4.0), note))
    f_far = float(fractions["far"])
    est_lo = f_far * float(inputs["min_K"]) * 1e6
    rows.append(Row("estimate: far pattern on low-signal regions, f(>5) x minimum sky", "~0.5 muK (1 % x 0.05 mK)",
                    est_lo, "muK", _within_factor(est_lo, 0.5),
                    f"with the median sky ({inputs['median_K'] * 1e3:.3f} mK) instead: {f_far * inputs['median_K'] * 1e6:.2f} muK"))
    return rows


def format_rows(rows: list[Row]) -> str:
    """Markdown table of rows."""
    out = ["| quantity | paper | ours | verdict | note |", "|---|---|---|---|---|"]
    for r in rows:
        val = "n/a" if r.ours is None else f"{r.ours:.3g} {r.unit}".strip()
        out.append(f"| {r.quantity} | {r.paper} | {val} | {'agree' if r.agree else 'differs'} | {r.note} |")
    return "\n".join(out)
