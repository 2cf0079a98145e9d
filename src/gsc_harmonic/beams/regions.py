"""Split of an antenna pattern into regions of beam-frame colatitude, and their integrals.

Regions are main [0, theta_1], intermediate [theta_1, theta_2], far [theta_2, pi]
(default theta_1 = 1.2 deg, theta_2 = 5 deg; any number of edges).  Each region
may use its own pattern (a user's GRASP file per region, on its native grid).

Sharp split: region r is J on [theta_{r-1}, theta_r].  Apodised split
(``apodise > 0``): region r is w_r(theta) J with C1 raised-cosine ramps of full
width ``apodise`` centred on each edge; w_r sums to exactly 1 at every theta,
so the regions still add up to the whole pattern (in the ramp the two
neighbouring regions' patterns are each weighted by their own w_r).

Degenerate patterns are refused by :func:`region_integrals` (docs/file_formats.md,
"Degenerate patterns"): a whole pattern whose integral of J is zero, and a region
whose pattern was read from a file (``Pattern.source``) and holds less than
:data:`NEGLIGIBLE_FRACTION` of the whole pattern's integral.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional, Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .base import Pattern
from .quadrature import ring_quadrature
from .stokes import local_to_ludwig3

__all__ = ["Region", "split_regions", "region_integral", "region_integrals", "pattern_norm", "integrated_fractions",
           "integrated_stokes_fractions", "DEFAULT_EDGES", "DEFAULT_NAMES", "NEGLIGIBLE_FRACTION"]

DEFAULT_EDGES = (np.radians(1.2), np.radians(5.0))
DEFAULT_NAMES = ("main", "intermediate", "far")
#: A region whose pattern comes from a file and whose integral of J is below this fraction of the whole
#: pattern's integral is refused (see :func:`region_integrals` for why this number).
NEGLIGIBLE_FRACTION = 1e-6


@dataclass(frozen=True)
class Region:
    """One region of the pattern: J restricted to theta_lo <= theta_bf <= theta_hi.

    Parameters
    ----------
    name : str
        ``"main"``, ``"intermediate"``, ``"far"`` or any label.
    pattern : Pattern
        The pattern evaluated in this region (for a user's GRASP files: the
        file assigned to the region, on its native grid).
    theta_lo, theta_hi : float
        Support of the region in beam-frame colatitude, radians.  For an
        apodised split this is the support of the taper (wider than the
        nominal edges).
    taper : callable, optional
        Weight w(theta) (radians -> [0, 1]) multiplying J inside the support;
        ``None`` means a sharp split (w = 1 on [theta_lo, theta_hi]).
        The tapers of all regions of a split sum to exactly 1 at every theta.
    theta_breaks : tuple of float
        Extra colatitudes (radians) where the taper has a kink (ramp ends), for
        quadratures.

    Notes
    -----
    :func:`region_integral` keeps each computed integral in the region (per quadrature
    setting), so checking the integrals when the regions are built costs nothing later.
    """

    name: str
    pattern: Pattern
    theta_lo: float
    theta_hi: float
    taper: Optional[Callable[[NDArray[np.float64]], NDArray[np.float64]]] = None
    theta_breaks: tuple = field(default=())
    _integrals: dict = field(default_factory=dict, init=False, compare=False, repr=False)

    def __post_init__(self) -> None:
        if not (0.0 <= self.theta_lo < self.theta_hi <= np.pi + 1e-12):
            raise ValueError(f"Region {self.name!r}: need 0 <= theta_lo < theta_hi <= 180 deg, got "
                             f"[{np.degrees(self.theta_lo)!r}, {np.degrees(self.theta_hi)!r}] deg")
        if self.theta_lo < self.pattern.theta_min - 1e-12 or self.theta_hi > self.pattern.theta_max + 1e-12:
            src = self.pattern.source
            raise ValueError(
                f"{src + ': ' if src else ''}Region {self.name!r} [{np.degrees(self.theta_lo):.6g}, "
                f"{np.degrees(self.theta_hi):.6g}] deg is not covered by pattern {self.pattern.name!r}, which covers "
                f"[{np.degrees(self.pattern.theta_min):.6g}, {np.degrees(self.pattern.theta_max):.6g}] deg")

    @property
    def breaks(self) -> NDArray[np.float64]:
        """All theta break points of this region's integrand (pattern grid nodes and taper kinks), radians."""
        return np.concatenate([np.asarray(self.pattern.theta_breaks, dtype=np.float64).ravel(),
                               np.asarray(self.theta_breaks, dtype=np.float64)])

    def power(self, theta: ArrayLike, phi: ArrayLike) -> NDArray[np.float64]:
        """Region's J(theta_bf, phi_bf): the pattern times the region's weight, zero outside.

        ``theta``, ``phi`` in radians.  Only points inside [theta_lo, theta_hi]
        are passed to the pattern.
        """
        theta = np.asarray(theta, dtype=np.float64)
        theta, phi = np.broadcast_arrays(theta, np.asarray(phi, dtype=np.float64))
        out = np.zeros(theta.shape)
        inside = (theta >= self.theta_lo) & (theta <= self.theta_hi)
        if np.any(inside):
            val = self.pattern.power(theta[inside], phi[inside])
            if self.taper is not None:
                val = val * self.taper(theta[inside])
            out[inside] = val
        return out


    @property
    def polarized(self) -> bool:
        """Whether the region's pattern has a polarized response."""
        return bool(getattr(self.pattern, "polarized", False))

    def stokes(self, theta: ArrayLike, phi: ArrayLike) -> NDArray[np.float64]:
        """Region's (I, Q, U, V)(theta_bf, phi_bf), shape (4, ...): the pattern's Stokes times the weight.

        The region's weight masks I, Q, U and V alike; zero outside
        [theta_lo, theta_hi].  Radians; Q, U in the beam frame's local basis.
        """
        theta = np.asarray(theta, dtype=np.float64)
        theta, phi = np.broadcast_arrays(theta, np.asarray(phi, dtype=np.float64))
        out = np.zeros((4,) + theta.shape)
        inside = (theta >= self.theta_lo) & (theta <= self.theta_hi)
        if np.any(inside):
            val = self.pattern.stokes(theta[inside], phi[inside])
            if self.taper is not None:
                val = val * self.taper(theta[inside])
            out[:, inside] = val
        return out

def _ramp(theta: NDArray, edge: float, width: float) -> NDArray:
    """C1 raised-cosine step: 0 below edge - width/2, 1 above edge + width/2."""
    x = np.clip((theta - (edge - 0.5 * width)) / width, 0.0, 1.0)
    return 0.5 - 0.5 * np.cos(np.pi * x)


def split_regions(patterns: Pattern | Sequence[Pattern], edges: Sequence[float] = DEFAULT_EDGES,
                  names: Sequence[str] | None = None, apodise: float = 0.0) -> list[Region]:
    """Split a pattern (or one pattern per region) at colatitude ``edges``.

    Parameters
    ----------
    patterns : Pattern or sequence of Pattern
        One pattern for all regions, or one per region (len(edges) + 1).
    edges : sequence of float
        Strictly increasing edges in (0, pi), radians.
    names : sequence of str, optional
        Region names; default main/intermediate/far for two edges, else region0...
    apodise : float
        Full width (radians) of the raised-cosine ramp at each edge; 0 = sharp.

    Returns
    -------
    list of Region
    """
    edges = [float(e) for e in edges]
    if any(not (0.0 < e < np.pi) for e in edges) or any(b <= a for a, b in zip(edges[:-1], edges[1:])):
        raise ValueError(f"region edges must be strictly increasing in (0, 180) deg, got {np.degrees(edges).tolist()}")
    nreg = len(edges) + 1
    if isinstance(patterns, Pattern):
        patterns = [patterns] * nreg
    patterns = list(patterns)
    if len(patterns) != nreg:
        raise ValueError(f"{len(edges)} edges need {nreg} patterns, got {len(patterns)}")
    if names is None:
        names = DEFAULT_NAMES if nreg == 3 else tuple(f"region{i}" for i in range(nreg))
    names = list(names)
    if len(names) != nreg:
        raise ValueError(f"{len(edges)} edges need {nreg} region names, got {names}")
    if apodise < 0:
        raise ValueError(f"apodise width must be >= 0, got {np.degrees(apodise)!r} deg")
    bounds = [0.0] + edges + [np.pi]
    if apodise > 0:
        gaps = np.diff(bounds)
        if np.any(gaps[1:-1] <= apodise) or gaps[0] <= 0.5 * apodise or gaps[-1] <= 0.5 * apodise:
            raise ValueError(f"apodise width {np.degrees(apodise):.4g} deg is wider than a region")
    regions = []
    for r in range(nreg):
        lo, hi = bounds[r], bounds[r + 1]
        if apodise == 0:
            regions.append(Region(names[r], patterns[r], lo, hi))
            continue
        e_lo = edges[r - 1] if r > 0 else None
        e_hi = edges[r] if r < nreg - 1 else None

        def taper(theta, e_lo=e_lo, e_hi=e_hi, w=apodise):
            out = np.ones_like(theta)
            if e_lo is not None:
                out = out * _ramp(theta, e_lo, w)
            if e_hi is not None:
                out = out * (1.0 - _ramp(theta, e_hi, w))
            return out

        s_lo = lo if e_lo is None else e_lo - 0.5 * apodise
        s_hi = hi if e_hi is None else e_hi + 0.5 * apodise
        kinks = tuple(e + d for e in (e_lo, e_hi) if e is not None for d in (-0.5 * apodise, 0.0, 0.5 * apodise))
        regions.append(Region(names[r], patterns[r], s_lo, s_hi, taper=taper, theta_breaks=kinks))
    return regions


def region_integral(region: Region, *, max_step: float = np.radians(0.25), order: int = 8, nphi: int = 720) -> float:
    """Integral of the region's J over its support, steradians x (units of J).

    Exact-edge ring quadrature (:mod:`gsc_harmonic.beams.quadrature`) split at
    the pattern's grid nodes and the taper's kinks.  Computed once per region and
    quadrature setting (kept in the region).
    """
    key = (float(max_step), int(order), int(nphi))
    if key not in region._integrals:
        q = ring_quadrature(region.theta_lo, region.theta_hi, breaks=region.breaks,
                            max_step=max_step, order=order, nphi=nphi)
        th, ph = np.meshgrid(q.theta, q.phi, indexing="ij")
        region._integrals[key] = q.integrate(region.power(th, ph))
    return region._integrals[key]


def _what(region: Region) -> str:
    src = region.pattern.source
    return f"region {region.name!r}" + (f" (file {src})" if src else f" (pattern {region.pattern.name!r})")


def region_integrals(regions: Sequence[Region], **kw) -> dict[str, float]:
    """Each region's integral of J (units of J x sr), refusing degenerate patterns.

    Refused (``ValueError`` naming the region and its file):

    * a whole pattern whose integral is zero (or not finite): there is no response to
      normalise the straylight by;
    * a region whose pattern was read from a file (``pattern.source``) and whose integral
      is below :data:`NEGLIGIBLE_FRACTION` = 1e-6 of the whole pattern's.  A file given
      for a region is meant to hold that region's response, and a real region holds far
      more (the reference pattern: 0.62 % in 1.2-5 deg, 1.0 % beyond 5 deg; a main beam
      ~98 %): a region below 1e-6 sees a G_r below 1e-6 of the sky temperature (sub-nK
      at the paper's levels, where 1 % gives 3.7 uK), so it is a wrong input (all-zero
      fields, the wrong file or units) far more likely than a result.  Below it, the other
      regions' fractions and G_r would silently change (an all-zero main-beam file makes
      the far G_r ~60 times larger).

    Regions of an analytic model (``source`` None) are not checked individually: a
    Gaussian has no far sidelobes, and a zero G_r there is the right answer.

    Parameters
    ----------
    regions : sequence of Region
    **kw
        Quadrature settings of :func:`region_integral`.

    Returns
    -------
    dict
        Region name -> integral of J over the region.
    """
    ints = {r.name: region_integral(r, **kw) for r in regions}
    total = float(sum(ints.values()))
    if not (np.isfinite(total) and total > 0.0):
        raise ValueError(f"the whole pattern's integral of J is {total:.6g} (zero response): "
                         + ", ".join(_what(r) for r in regions) + " hold no power")
    for r in regions:
        if r.pattern.source is not None and ints[r.name] < NEGLIGIBLE_FRACTION * total:
            raise ValueError(f"{r.pattern.source}: region {r.name!r} [{np.degrees(r.theta_lo):.6g}, "
                             f"{np.degrees(r.theta_hi):.6g}] deg: its integral of J is {ints[r.name]:.3g}, "
                             f"{ints[r.name] / total:.3g} of the whole pattern's (below {NEGLIGIBLE_FRACTION:g}): "
                             f"the file holds (almost) no power in its region (all-zero fields? the wrong file "
                             f"or units?)")
    return ints


def pattern_norm(regions: Sequence[Region], **kw) -> float:
    """Integral of the whole pattern, sum of the regions' integrals (the denominator of every G_r).

    Degenerate patterns are refused (:func:`region_integrals`).
    """
    return float(sum(region_integrals(regions, **kw).values()))


def integrated_fractions(regions: Sequence[Region], **kw) -> dict[str, float]:
    """Fraction of the whole pattern's integral in each region (they sum to 1); degenerate patterns refused
    (:func:`region_integrals`)."""
    ints = region_integrals(regions, **kw)
    tot = sum(ints.values())
    return {k: v / tot for k, v in ints.items()}


def integrated_stokes_fractions(regions: Sequence[Region], *, max_step: float = np.radians(0.25), order: int = 8,
                                nphi: int = 720) -> dict[str, dict[str, float]]:
    """Polarized fractions of each region: its integrals of Q, U, |P|, V and cross/co power over its integral of I.

    Parameters
    ----------
    regions : sequence of Region
        The regions (their patterns' :meth:`~gsc_harmonic.beams.base.Pattern.stokes`).
    max_step, order, nphi
        The exact-edge ring quadrature (radians; see :func:`region_integral`).

    Returns
    -------
    dict
        Region name -> ``{"Q", "U", "P", "V", "cross_to_co"}``: the region's integrals of
        Q, U (local (e_theta, e_phi) basis), |P| = sqrt(Q^2 + U^2) and V, each over its
        integral of I (dimensionless); and ``cross_to_co`` = integral |cx|^2 / integral |co|^2 on
        the x co-polar Ludwig-3 basis, (I - Q3) / (I + Q3) integrated (docs/conventions.md,
        polarization).  An unpolarized region gives Q = U = P = V = 0 and cross_to_co = 1.
    """
    out = {}
    for r in regions:
        q = ring_quadrature(r.theta_lo, r.theta_hi, breaks=r.breaks, max_step=max_step, order=order, nphi=nphi)
        th, ph = np.meshgrid(q.theta, q.phi, indexing="ij")
        i, qq, uu, vv = r.stokes(th, ph)
        q3, _ = local_to_ludwig3(qq, uu, ph)
        total = q.integrate(i)
        frac = {"Q": q.integrate(qq), "U": q.integrate(uu), "P": q.integrate(np.hypot(qq, uu)), "V": q.integrate(vv)}
        frac = {k: (v / total if total > 0 else 0.0) for k, v in frac.items()}
        co = q.integrate(i + q3)
        frac["cross_to_co"] = q.integrate(i - q3) / co if co > 0 else float("inf")
        out[r.name] = frac
    return out
