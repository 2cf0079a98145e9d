"""Harmonic engine: Wandelt-Gorski total convolution through ``ducc0.totalconvolve``.

For each region r the sky a_lm (galactic, K) and the region's b_lk
(:func:`gsc_harmonic.beams.expand.region_beam_alm`, k <= kmax) feed one
``ducc0.totalconvolve.Interpolator`` (float64) or ``Interpolator_f`` (float32),
built once and reused for every chunk of samples.  The pointing of a sample
is the ducc0 Euler triple (theta, phi, psi) of its beam frame
(:func:`gsc_harmonic.conventions.frames_to_euler`), and

    G_r = Interpolator_r(theta, phi, psi) / integral_4pi J dOmega,

the division done once, on the sky a_lm handed to the interpolator (G is linear
in them), so that ducc0's output is G_r itself.

A caller that already has a region's b_lk (e.g. saved from an earlier
``region_beam_alm``, or the same array handed to another code) passes them as
``beam_alm``: the quadrature is skipped and the region's integral is taken from
the monopole, integral_r J dOmega = sqrt(4 pi) Re b_00 (docs/conventions.md #10:
Y_00 = 1 / sqrt(4 pi) on any region), so that the norm is the one the quadrature
would give to round-off.

Polarization (docs/conventions.md, polarized signal): when both the sky and a region
are polarized (:attr:`Sky.polarized`, :attr:`Region.polarized`) that region's
interpolator has three components, the sky's T, E, B a_lm (:meth:`Sky.alm_teb`,
divided by the norm) and the region's T, E, B beam a_lm (``region_beam_alm(...,
pol=True)``: T from I, E and B from the beam's Q, U), with ``separate=False``, so
that ducc0 returns

    d_r = integral_r (I_b T + Q_b Q + U_b U) dOmega / integral_4pi I dOmega

with the beam's Q_b, U_b referred to the sky's local basis at each point.  psi is
the same angle as for intensity (x_bf from e_theta toward e_phi, a detector's psi_pol
included by the scan), with no offset of any kind.  Every other region (and every
region of an intensity-only sky) takes the one-component path unchanged: the same
arrays handed to ducc0, the same numbers.

Accuracy is set per region by (lmax, kmax, epsilon, precision): the sky is
truncated at the region's lmax, the beam at its kmax, and ducc0 interpolates
to relative accuracy ~epsilon (float32 bottoms out near 1e-5..1e-4).
This module never imports the direct engine.
"""
from __future__ import annotations

import logging
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import pairwise

import ducc0
import numpy as np
from numpy.typing import NDArray
from tqdm.auto import tqdm

from ..beams.expand import region_beam_alm
from ..beams.regions import Region
from ..sky.base import Sky

log = logging.getLogger(__name__)

__all__ = ["HEAP_TRIM_GIB", "HarmonicEngine", "HarmonicSettings", "interpolator_memory_bytes", "keep_freed_heap"]

#: freed heap memory (GiB) that a process with an engine keeps for reuse instead of returning it to the
#: system at every ``free`` (``ducc0.misc.set_heap_trim_limit``).  Each ``interpol`` call allocates its
#: output and index arrays (~12 bytes per sample) and frees them on return; with the C library's default
#: the heap can be trimmed and grown again call after call, so that every call pays its page faults anew,
#: in system time.  Measured (``validate/benchmark_heap_trim.py --settings configured``, docs/mission.md):
#: the planck preset's three regions at its configured lmax / kmax, in the mission's calls of 2.8e6
#: samples, faulted 8e-3 pages and spent ~90 ns of system time per sample without the limit, none with
#: it (1.7x the time).  It bounds what the process keeps of freed memory, not what it uses.
HEAP_TRIM_GIB = 1.0


def keep_freed_heap(gbytes: float = HEAP_TRIM_GIB) -> bool:
    """Let this process keep up to ``gbytes`` GiB of freed heap for reuse (process-wide, from here on).

    ``ducc0.misc.set_heap_trim_limit``; it changes only when the C library returns freed memory to
    the system, never a result.  Returns False (and logs it) where the platform's allocator has no
    such limit (it is then left as it is).
    """
    done = bool(ducc0.misc.set_heap_trim_limit(float(gbytes)))
    if not done:
        log.debug("keep_freed_heap: this platform's allocator has no heap trim limit; left as it is")
    return done


@dataclass(frozen=True)
class HarmonicSettings:
    """Accuracy and resources of one region's interpolator.

    Parameters
    ----------
    lmax : int
        Maximum multipole of sky and beam.
    kmax : int
        Maximum azimuthal order of the beam (<= lmax).
    epsilon : float
        Requested interpolation accuracy (relative), 1e-13 ... 1e-1.
    precision : {"float64", "float32"}
        ``Interpolator`` or ``Interpolator_f``.
    nthreads : int
        Threads (0 = all hardware threads).
    """

    lmax: int
    kmax: int
    epsilon: float = 1e-5
    precision: str = "float64"
    nthreads: int = 0

    def __post_init__(self) -> None:
        if int(self.lmax) != self.lmax or self.lmax < 1:
            raise ValueError(f"HarmonicSettings.lmax = {self.lmax!r}: must be an integer >= 1")
        if int(self.kmax) != self.kmax or not (0 <= self.kmax <= self.lmax):
            raise ValueError(f"HarmonicSettings.kmax = {self.kmax!r}: must be an integer in [0, lmax={self.lmax}]")
        if not (1e-13 <= self.epsilon <= 1e-1):
            raise ValueError(f"HarmonicSettings.epsilon = {self.epsilon!r}: must be in [1e-13, 1e-1]")
        if self.precision not in ("float64", "float32"):
            raise ValueError(f"HarmonicSettings.precision = {self.precision!r}: must be 'float64' or 'float32'")
        if self.precision == "float32" and self.epsilon < 1e-6:
            raise ValueError(f"HarmonicSettings: epsilon = {self.epsilon!r} is below what float32 reaches (>= 1e-6)")
        if int(self.nthreads) != self.nthreads or self.nthreads < 0:
            raise ValueError(f"HarmonicSettings.nthreads = {self.nthreads!r}: must be an integer >= 0")


def interpolator_memory_bytes(lmax: int, kmax: int, epsilon: float, precision: str = "float64",
                              npoints: int = 10**9, nthreads: int = 1, ncomp: int = 1,
                              separate: bool = False) -> int:
    """Bytes of the data cube an Interpolator built like :class:`HarmonicEngine` builds it would allocate.

    Uses ``ConvolverPlan`` with the same ``npoints`` overload (ducc0 picks its own
    oversampling), so nothing is allocated; the cube is Npsi x Ntheta x Nphi
    values of the chosen precision, times ``ncomp`` only when ``separate`` is True:
    with ``separate=False`` (the engine's choice) ducc0 adds the components into one
    cube, so a three-component (T, E, B) interpolator needs the memory of a
    one-component one (measured with ducc0 0.42: peak RSS 2.42 GB for ncomp = 1 and 3
    at lmax = kmax = 256, epsilon = 1e-4; 7.25 GB with ``separate=True``).

    Parameters
    ----------
    lmax, kmax : int
        Maximum multipole and beam azimuthal order.
    epsilon : float
        Requested accuracy.
    precision : {"float64", "float32"}
        Value type of the cube (8 or 4 bytes).
    npoints : int
        The ``npoints`` hint the interpolator gets.
    nthreads : int
        Threads of the plan (does not change the size).
    ncomp : {1, 3}
        Components (T; or T, E, B).
    separate : bool
        Whether the components keep separate cubes.

    Returns
    -------
    int
        Bytes.
    """
    if int(ncomp) not in (1, 3):
        raise ValueError(f"interpolator_memory_bytes: ncomp = {ncomp!r} must be 1 or 3")
    plan_cls = ducc0.totalconvolve.ConvolverPlan if precision == "float64" else ducc0.totalconvolve.ConvolverPlan_f
    plan = plan_cls(lmax=int(lmax), kmax=int(kmax), npoints=int(npoints), epsilon=float(epsilon),
                    nthreads=int(nthreads))
    itemsize = 8 if precision == "float64" else 4
    cubes = int(ncomp) if separate else 1
    return cubes * int(plan.Npsi()) * int(plan.Ntheta()) * int(plan.Nphi()) * itemsize


class HarmonicEngine:
    """Per-region total-convolution interpolators for one sky.

    Parameters
    ----------
    sky : Sky
        Galactic sky (K): intensity only, or T, Q, U (:attr:`Sky.polarized`).
    regions : sequence of Region
        Pattern regions; a polarized region (:attr:`Region.polarized`) of a polarized sky
        gets a three-component (T, E, B) interpolator (module docstring).
    settings : HarmonicSettings or sequence of them (one per region) or mapping name -> settings.
    norm : float, optional
        Integral of the whole pattern (units of J x sr).  Default: the sum of
        the given regions' integrals, which is right when the regions cover
        the sphere (a warning is logged otherwise).
    chunk : int
        Most samples per ``interpol`` call (default 4e6).  Up to it a call's output is
        returned as it is, without a copy; longer inputs go in equal calls of at most
        ``chunk`` (ducc0 is fastest with calls of ~1e6 samples or more; docs/mission.md,
        Performance).
    npoints : int, optional
        Expected total number of samples (a performance hint for ducc0).
    heap_trim_gib : float or None
        Freed heap (GiB) the process keeps for reuse once the engine is built
        (:func:`keep_freed_heap`, process-wide; default :data:`HEAP_TRIM_GIB`), so that
        repeated ``interpol`` calls do not fault their arrays' pages in anew; None leaves
        the allocator as it is.  Set after the set-up, so that the set-up's own peak
        memory is not raised by what it freed.
    beam_alm : mapping of str to numpy.ndarray, optional
        Precomputed b_lk per region name, exactly what
        :func:`gsc_harmonic.beams.expand.region_beam_alm` returns for that region at its
        settings' (lmax, kmax): complex, units of J x sr, healpy layout with mmax = kmax,
        shape (nalm,) for a one-component region, (3, nalm) = T, E, B for a polarized
        region of a polarized sky (nalm = (kmax + 1)(lmax + 1) - kmax (kmax + 1) / 2).
        For a region named here the quadrature is skipped (``timings["<region>/beam_alm_s"]``
        = 0.0) and its integral (J x sr, the default ``norm``'s part) is
        sqrt(4 pi) Re b_00 of the T (or only) component, docs/conventions.md #10; the
        other regions' b_lk are computed.  An unknown region name, another shape, a
        non-complex dtype, a NaN or inf, or an integral <= 0 raises ``ValueError`` (naming
        the region, the field and the value); a ``beam_alm`` that is not a mapping ``TypeError``.
    """

    def __init__(self, sky: Sky, regions: Sequence[Region],
                 settings: HarmonicSettings | Sequence[HarmonicSettings] | Mapping[str, HarmonicSettings],
                 *, norm: float | None = None, chunk: int = 4_000_000, npoints: int | None = None,
                 heap_trim_gib: float | None = HEAP_TRIM_GIB,
                 beam_alm: Mapping[str, NDArray[np.complexfloating]] | None = None):
        if heap_trim_gib is not None and not (np.isfinite(heap_trim_gib) and heap_trim_gib >= 0):
            raise ValueError(f"HarmonicEngine: heap_trim_gib = {heap_trim_gib!r} must be finite and >= 0, or None")
        self.sky = sky
        self.regions = list(regions)
        if isinstance(settings, HarmonicSettings):
            settings = [settings] * len(self.regions)
        elif isinstance(settings, Mapping):
            missing = [r.name for r in self.regions if r.name not in settings]
            if missing:
                raise ValueError(f"HarmonicEngine: no settings for regions {missing}")
            settings = [settings[r.name] for r in self.regions]
        self.settings = list(settings)
        if len(self.settings) != len(self.regions):
            raise ValueError(f"HarmonicEngine: {len(self.regions)} regions but {len(self.settings)} settings")
        if int(chunk) < 1:
            raise ValueError(f"HarmonicEngine: chunk = {chunk!r} must be >= 1")
        self.chunk = int(chunk)
        self.npoints = None if npoints is None else int(npoints)
        self.timings: dict[str, float] = {}
        self.integrals: dict[str, float] = {}
        self._interp: dict[str, object] = {}
        self._dtype: dict[str, type] = {}
        #: components of each region's interpolator: 3 (T, E, B) where sky and region are polarized, else 1
        self.ncomp: dict[str, int] = {r.name: 3 if (sky.polarized and r.polarized) else 1 for r in self.regions}
        beams = _given_beam_alm(beam_alm, self.regions, self.settings, self.ncomp)
        for region, st in zip(self.regions, self.settings):  # b_lk first: the default norm needs every integral
            if region.name in beams:
                self.integrals[region.name] = _integral_from_monopole(region.name, beams[region.name])
                self.timings[f"{region.name}/beam_alm_s"] = 0.0
                log.info("HarmonicEngine: region %s: b_lk given (lmax=%d, kmax=%d), quadrature skipped; "
                         "integral sqrt(4 pi) Re b_00 = %.6e", region.name, st.lmax, st.kmax,
                         self.integrals[region.name])
                continue
            t0 = time.perf_counter()
            if self.ncomp[region.name] == 3:
                if st.kmax < 2:
                    log.warning("HarmonicEngine: region %s is polarized but kmax = %d < 2: a co-polar beam's "
                                "polarization (k = 2 in its E, B) is cut", region.name, st.kmax)
                beams[region.name], self.integrals[region.name] = region_beam_alm(
                    region, st.lmax, st.kmax, nthreads=int(st.nthreads), pol=True)
            else:
                beams[region.name], self.integrals[region.name] = region_beam_alm(region, st.lmax, st.kmax,
                                                                                   nthreads=int(st.nthreads))
            self.timings[f"{region.name}/beam_alm_s"] = time.perf_counter() - t0
        total = float(sum(self.integrals.values()))
        if norm is None:
            covered = _covers_sphere(self.regions)
            if not covered:
                log.warning("HarmonicEngine: regions do not cover the sphere; normalising by their sum only")
            norm = total
        if not (np.isfinite(norm) and norm > 0):
            raise ValueError(f"HarmonicEngine: norm = {norm!r} must be finite and > 0")
        self.norm = float(norm)
        for region, st in zip(self.regions, self.settings):
            self._build(region, st, beams.pop(region.name))
        if heap_trim_gib is not None:  # once built: what the set-up freed was returned, its peak is as it was
            keep_freed_heap(float(heap_trim_gib))

    def _build(self, region: Region, st: HarmonicSettings, blm: NDArray[np.complex128]) -> None:
        t1 = time.perf_counter()
        nthreads = int(st.nthreads)
        if st.precision == "float64":
            cls, cdt, self._dtype[region.name] = ducc0.totalconvolve.Interpolator, np.complex128, np.float64
        else:
            cls, cdt, self._dtype[region.name] = ducc0.totalconvolve.Interpolator_f, np.complex64, np.float32
        if self.ncomp[region.name] == 3:  # T, E, B of sky and beam; separate=False adds them: d_r itself
            sky_in = (self.sky.alm_teb(st.lmax) / self.norm).astype(cdt)
            beam_in = np.asarray(blm).astype(cdt)
            nalm = _nalm(int(st.lmax), int(st.kmax))  # healpy layout, mmax = kmax
            if beam_in.shape != (3, nalm):
                raise ValueError(f"HarmonicEngine: region {region.name!r}: polarized beam a_lm have shape "
                                 f"{beam_in.shape}, expected (3, {nalm})")
        else:
            slm = self.sky.alm(st.lmax) / self.norm  # G_r = sum s_lm b_lk D / N: ducc0 returns G_r itself
            sky_in, beam_in = slm.astype(cdt)[None, :], blm.astype(cdt)[None, :]
        kw = {"sky": sky_in, "beam": beam_in, "separate": False, "lmax": int(st.lmax), "kmax": int(st.kmax),
              "epsilon": float(st.epsilon), "nthreads": nthreads}
        if self.npoints is not None:
            kw["npoints"] = max(self.npoints, 1)
        self._interp[region.name] = cls(**kw)
        t2 = time.perf_counter()
        self.timings[f"{region.name}/interpolator_setup_s"] = t2 - t1
        log.info("harmonic %s: lmax=%d kmax=%d eps=%.1e %s ncomp=%d; b_lk %.2fs, interpolator %.2fs",
                 region.name, st.lmax, st.kmax, st.epsilon, st.precision, self.ncomp[region.name],
                 self.timings[f"{region.name}/beam_alm_s"], t2 - t1)

    def convolve_pointing(self, ptg: NDArray[np.float64], progress: bool = False, *,
                          check: bool = True) -> dict[str, NDArray[np.float64]]:
        """G_r (K) for pointings ``ptg`` (..., 3) = (theta, phi, psi) in radians, per region name.

        For a polarized region of a polarized sky G_r is the polarized signal d_r of the module
        docstring (psi the detector's polarization angle, docs/conventions.md #8, #15).

        The pointing of beam frames (..., 3, 3) is :func:`gsc_harmonic.conventions.frames_to_euler`'s.

        ``check=True`` rejects NaN/inf and theta outside [0, pi], and reduces phi into
        [0, 2 pi] where needed (ducc0 asserts it).  ``check=False`` skips this (about 5 %
        of an interpolation's time) for a caller whose pointing is in range by
        construction, as :meth:`gsc_harmonic.scan.planck.PlanckScan.pointing`'s is.
        """
        ptg = np.asarray(ptg, dtype=np.float64)
        if ptg.shape[-1] != 3:
            raise ValueError(f"pointing must have shape (..., 3), got {ptg.shape}")
        flat = ptg.reshape(-1, 3)
        if flat.size and check:
            # contiguous whole-array reductions (NaN propagates, inf shows): numpy's axis-0
            # reductions of an (N, 3) array cost ~20x more, as much as one region's interpolation
            if not (np.isfinite(flat.min()) and np.isfinite(flat.max())):
                raise ValueError("pointing contains NaN or inf")
            theta, phi = flat[:, 0], flat[:, 1]
            if theta.min() < 0 or theta.max() > np.pi:
                raise ValueError("pointing theta must lie in [0, pi]")
            if phi.min() < 0 or phi.max() > 2.0 * np.pi:  # ducc0 asserts phi in [0, 2 pi]: reduce only when needed
                flat = flat.copy()
                flat[:, 1] = np.mod(flat[:, 1], 2.0 * np.pi)
        out = {}
        bar = None
        if progress:
            bar = tqdm(total=len(self.regions) * flat.shape[0], unit="sample", desc="harmonic", leave=False)
        n = flat.shape[0]
        calls = max(1, -(-n // self.chunk))
        bounds = [n * i // calls for i in range(calls + 1)]  # equal calls of at most self.chunk
        for region in self.regions:
            t0 = time.perf_counter()
            interp, dt = self._interp[region.name], self._dtype[region.name]
            if n == 0:
                res = np.empty(0, dtype=np.float64)
            elif calls == 1:  # ducc0's output (already divided by the norm) is the result: no copy
                res = interp.interpol(np.ascontiguousarray(flat, dtype=dt))[0]
                res = res if res.dtype == np.float64 else res.astype(np.float64)
                if bar is not None:
                    bar.update(n)
            else:
                res = np.empty(n, dtype=np.float64)
                for a, b in pairwise(bounds):
                    res[a:b] = interp.interpol(np.ascontiguousarray(flat[a:b], dtype=dt))[0]
                    if bar is not None:
                        bar.update(b - a)
            out[region.name] = res.reshape(ptg.shape[:-1])
            self.timings[f"{region.name}/interpol_s"] = self.timings.get(f"{region.name}/interpol_s", 0.0) + \
                time.perf_counter() - t0
        if bar is not None:
            bar.close()
        return out


def _nalm(lmax: int, kmax: int) -> int:
    """Size of a healpy a_lm array with mmax = kmax."""
    return (kmax + 1) * (lmax + 1) - kmax * (kmax + 1) // 2


def _given_beam_alm(beam_alm: Mapping[str, NDArray] | None, regions: Sequence[Region],
                    settings: Sequence[HarmonicSettings],
                    ncomp: Mapping[str, int]) -> dict[str, NDArray[np.complex128]]:
    """The caller's b_lk per region name, checked (names, shape, dtype, finiteness) and as complex128."""
    if beam_alm is None:
        return {}
    if not isinstance(beam_alm, Mapping):
        raise TypeError(f"HarmonicEngine: beam_alm must be a mapping region name -> b_lk, got "
                        f"{type(beam_alm).__name__}")
    names = [r.name for r in regions]
    unknown = [k for k in beam_alm if k not in names]
    if unknown:
        raise ValueError(f"HarmonicEngine: beam_alm: unknown region names {unknown} (regions: {names})")
    out = {}
    for region, st in zip(regions, settings):
        if region.name not in beam_alm:
            continue
        field = f"beam_alm[{region.name!r}]"
        arr = np.asarray(beam_alm[region.name])
        if arr.dtype.kind != "c":
            raise ValueError(f"HarmonicEngine: {field}: dtype {arr.dtype} is not complex (b_lk are complex, "
                             "as region_beam_alm returns them)")
        nalm = _nalm(int(st.lmax), int(st.kmax))
        expected = (3, nalm) if ncomp[region.name] == 3 else (nalm,)
        if arr.shape != expected:
            what = "T, E, B of a polarized region of a polarized sky" if len(expected) == 2 else "one component"
            raise ValueError(f"HarmonicEngine: {field}: shape {arr.shape}, expected {expected} ({what}, healpy "
                             f"layout lmax={st.lmax}, mmax=kmax={st.kmax})")
        bad = ~np.isfinite(arr)
        if bad.any():
            first = tuple(int(i) for i in np.argwhere(bad)[0])
            raise ValueError(f"HarmonicEngine: {field}: {int(bad.sum())} non-finite values, the first "
                             f"{complex(arr[first])!r} at index {first}")
        out[region.name] = np.ascontiguousarray(arr, dtype=np.complex128)
    return out


def _integral_from_monopole(name: str, blm: NDArray[np.complex128]) -> float:
    """integral_r J dOmega = sqrt(4 pi) Re b_00 of the T (or only) component (docs/conventions.md #10), > 0."""
    b00 = complex(blm.reshape(-1, blm.shape[-1])[0, 0])
    integral = float(np.sqrt(4.0 * np.pi) * b00.real)
    if not integral > 0:
        raise ValueError(f"HarmonicEngine: beam_alm[{name!r}]: b_00 = {b00!r} gives the region's integral "
                         f"sqrt(4 pi) Re b_00 = {integral!r}, which must be > 0")
    return integral


def _covers_sphere(regions: Sequence[Region]) -> bool:
    spans = sorted((r.theta_lo, r.theta_hi) for r in regions)
    reach = 0.0
    for lo, hi in spans:
        if lo > reach + 1e-9:
            return False
        reach = max(reach, hi)
    return reach >= np.pi - 1e-9
