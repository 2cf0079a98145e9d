"""Orchestration only: configuration -> pointings -> pattern regions -> sky -> engine -> products.

No physics is defined here; every convention lives in the modules it calls.
"""
from __future__ import annotations

import logging
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Sequence

import healpy as hp
import numpy as np
from numpy.typing import NDArray

from ..beams.analytic import EllipticalGaussianPattern, GaussianPattern, SchematicPattern
from ..beams.base import Pattern
from ..beams.gridded import pattern_from_grasp
from ..beams.reference_files import read_reference_patterns, write_reference_grasp
from ..beams.regions import Region, region_integral, region_integrals, split_regions
from ..config import BeamConfig, RunConfig, SkyConfig
from ..conventions import frames_to_euler
from ..convolve.direct import convolve_direct
from ..convolve.harmonic import HarmonicEngine, HarmonicSettings
from ..io.maps_fits import fits_has_qu_columns
from ..maps.binning import coadd, pixel_of_pointing
from ..maps.pol_binning import bin_pol_streams
from ..scan.from_config import scan_from_config
from ..models.cmb import cmb_sky_tqu
from ..sky import galaxy, galaxy_pol, schematic
from ..sky.base import Sky
from ..sky.fits import check_fits_sky_file, read_fits_sky
from .polarization import PolMaps, detector_frames, detector_pointing, is_polarized
from .summary import run_summary, stream_summary

log = logging.getLogger(__name__)

__all__ = ["build_patterns", "build_regions", "build_sky", "harmonic_settings",
           "Products", "simulate", "compute_signals", "summary"]




def build_patterns(beam: BeamConfig, pattern_dir: str | Path | None = None) -> list[Pattern]:
    """One pattern per region, from the ``[beam]`` section.

    ``pattern = "reference"`` writes the reference GRASP files into
    ``pattern_dir`` (a temporary directory if None) and reads them back; a
    region with its own file (``beam.main`` / ``intermediate`` / ``far``) uses it
    on its native grid instead.
    """
    names = list(beam.region_names)
    files = beam.region_files
    if beam.pattern == "reference":
        needed = [n for n in names if n not in files]
        ref: dict[str, Pattern] = {}
        if needed:
            if pattern_dir is None:
                with tempfile.TemporaryDirectory(prefix="gsc_reference_") as tmp:
                    ref = read_reference_patterns(write_reference_grasp(tmp))
            else:
                ref = read_reference_patterns(write_reference_grasp(pattern_dir))
        # a region named other than main/intermediate/far takes the far (full-sphere) file
        base = [ref.get(n, ref.get("far")) if n not in files else None for n in names]
    elif beam.pattern == "gaussian":
        if beam.ellipticity_axis_ratio == 1.0:
            p = GaussianPattern(np.radians(beam.gaussian_fwhm_arcmin / 60.0))
        else:
            p = EllipticalGaussianPattern(np.radians(beam.gaussian_fwhm_arcmin / 60.0),
                                          beam.ellipticity_axis_ratio, np.radians(beam.ellipticity_angle_deg))
        base = [p] * len(names)
    elif beam.pattern == "schematic":
        base = [SchematicPattern()] * len(names)
    else:  # validated by the config; kept for library callers
        raise ValueError(f"beam.pattern = {beam.pattern!r}: expected 'reference', 'gaussian' or 'schematic'")
    out = []
    for n, b in zip(names, base):
        out.append(pattern_from_grasp(files[n], copol=beam.copol) if n in files else b)
    return out


def build_regions(beam: BeamConfig, pattern_dir: str | Path | None = None) -> list[Region]:
    """Regions of the ``[beam]`` section (edges, names, apodisation), each with its pattern.

    Degenerate patterns (a zero whole pattern, a file with no power in its region) are
    refused here (:func:`gsc_harmonic.beams.regions.region_integrals`; the integrals are kept).
    """
    patterns = build_patterns(beam, pattern_dir)
    regions = split_regions(patterns, edges=np.radians(beam.edges_deg), names=beam.region_names,
                            apodise=np.radians(beam.apodise_deg))
    region_integrals(regions)
    return regions


def build_sky(sky: SkyConfig) -> Sky:
    """The ``[sky]`` section's sky (galactic, K).

    A FITS source is read as T, Q, U when its second and third fields are named as Stokes
    Q and U (:func:`gsc_harmonic.io.maps_fits.fits_has_qu_columns`; healpy's, Planck's and
    this package's polarized ``maps.fits`` names), in ``sky.pol_convention`` unless its
    header says (``POLCCONV``); otherwise its first field is read as T.  Its NaN, inf and
    ``UNSEEN`` pixels are refused or filled as ``sky.fill`` says; anything but a regular
    file holding a HEALPix table is refused before it is opened (a FIFO would block).
    """
    if sky.source == "galaxy30":  # 72.0 / 60.0 == 1.2 (the same double): the default sky keeps its bits
        return galaxy.galaxy30(nside=sky.nside, seed=sky.seed, fwhm_deg=sky.fwhm_arcmin / 60.0)
    if sky.source == "galaxy30_pol":  # galaxy30's T (the same bits) with Q, U
        return galaxy_pol.galaxy30_pol(nside=sky.nside, seed=sky.seed, fwhm_deg=sky.fwhm_arcmin / 60.0)
    if sky.source == "cmb_pol":
        return cmb_sky_tqu(nside=sky.nside, seed=sky.seed, r=sky.cmb_r)
    if sky.source == "spot_ngp":
        return schematic.spot_ngp(sky.nside)
    if sky.source == "slab_ecliptic":
        return schematic.slab_ecliptic(sky.nside)
    if sky.source == "slab_galactic":
        return schematic.slab_galactic(sky.nside)
    # the header's COORDSYS (and POLCCONV) win; T, Q, U when the table's fields 1, 2 are named Q, U
    check_fits_sky_file(sky.source)  # from stat and headers, before fits_has_qu_columns opens it
    return read_fits_sky(sky.source, default_coord=sky.coord, pol=fits_has_qu_columns(sky.source),
                         default_pol_convention=sky.pol_convention, fill=None if sky.fill == "none" else sky.fill)


def harmonic_settings(cfg: RunConfig) -> list[HarmonicSettings]:
    """Per-region :class:`HarmonicSettings` from ``[engine]``."""
    e = cfg.engine
    return [HarmonicSettings(lmax=r.lmax, kmax=r.kmax, epsilon=e.epsilon, precision=e.precision, nthreads=e.nthreads)
            for r in cfg.region_engines()]


@dataclass
class Products:
    """Everything a run produces (before it is written).

    Attributes
    ----------
    pointing : numpy.ndarray
        (n_s, n_p, 3) ducc0 angles (theta, phi, psi) of the beam centre, radians, galactic,
        psi as the scan gives it (without a detector's psi_pol: :meth:`detector_pointing`).
    pixel : numpy.ndarray
        (n_s, n_p) int64 RING pixel of the beam centre at the output nside (the paper's N),
        shared by every detector.
    signals : dict
        Region name -> (n_s, n_p) float64 stream G_r in K (the paper's G matrices) of the
        first detector (the one the figures show).
    maps, hits :
        Co-added mean maps per region over all detectors (K, UNSEEN where unobserved) and
        hit counts.
    fractions : dict
        Region name -> fraction of the whole pattern's integral.
    norm : float
        The whole pattern's integral (units of J x sr).
    timings : dict
        Seconds per stage.
    engine : str
    regions : list of Region
        The pattern regions the engines integrated (for the pattern figures).
    lambda_deg : numpy.ndarray
        Ecliptic longitude of each ring's spin axis (anti-Sun direction), degrees.
    alpha_deg : float
        Spin-axis to line-of-sight angle, degrees.
    detectors : list of str
        Detector names, in order (``scan.detectors()``); one by default.
    psi_pol : numpy.ndarray
        (n_det,) polarization angle of each detector, radians.
    detector_signals : dict
        Detector -> region -> (n_s, n_p) stream, K (``signals`` is the first's).
    pol : PolMaps or None
        I, Q, U maps over all detectors of a polarized run (:mod:`.polarization`), else None.
    """

    pointing: NDArray[np.float64]
    pixel: NDArray[np.int64]
    signals: dict[str, NDArray[np.float64]]
    maps: dict[str, NDArray[np.float64]]
    hits: NDArray[np.int64]
    fractions: dict[str, float]
    norm: float
    nside: int
    engine: str
    timings: dict[str, float] = field(default_factory=dict)
    regions: list = field(default_factory=list)
    lambda_deg: NDArray[np.float64] | None = None
    alpha_deg: float | None = None
    detectors: list[str] = field(default_factory=list)
    psi_pol: NDArray[np.float64] = field(default_factory=lambda: np.zeros(1))
    detector_signals: dict[str, dict[str, NDArray[np.float64]]] = field(default_factory=dict)
    pol: PolMaps | None = None

    def detector_pointing(self, i: int) -> NDArray[np.float64]:
        """(n_s, n_p, 3) pointing of detector i: psi + its psi_pol (radians, exactly; ``pointing`` when 0)."""
        return detector_pointing(self.pointing, float(self.psi_pol[i]))


def compute_signals(frames: NDArray[np.float64], sky: Sky, regions: Sequence[Region], *, engine: str,
                    settings: Sequence[HarmonicSettings] | None = None, direct_nside: Sequence[int] | None = None,
                    norm: float | None = None, progress: bool = False, timings: dict[str, float] | None = None,
                    pointing: NDArray[np.float64] | None = None) -> dict[str, NDArray[np.float64]]:
    """G_r for frames (..., 3, 3) with the harmonic or the direct engine (same inputs, same outputs).

    The harmonic engine interpolates at the frames' ducc0 pointing, ``pointing`` (..., 3) when
    the caller has it already (:func:`gsc_harmonic.conventions.frames_to_euler` of ``frames``),
    else computed here; the direct engine integrates over the frames themselves.
    """
    timings = {} if timings is None else timings
    if norm is None:
        norm = float(sum(region_integral(r) for r in regions))
    shape = frames.shape[:-2]
    if engine == "harmonic":
        if settings is None:
            raise ValueError("compute_signals: the harmonic engine needs settings")
        ptg = frames_to_euler(frames) if pointing is None else pointing
        eng = HarmonicEngine(sky, regions, settings, norm=norm, npoints=int(np.prod(shape)))
        out = eng.convolve_pointing(ptg, progress=progress)
        timings.update({f"harmonic/{k}": v for k, v in eng.timings.items()})
        return out
    if engine == "direct":
        if direct_nside is None:
            raise ValueError("compute_signals: the direct engine needs direct_nside")
        flat = frames.reshape(-1, 3, 3)
        out = {}
        for r, ns in zip(regions, direct_nside):
            t0 = time.perf_counter()
            out[r.name] = convolve_direct(flat, sky, r, nside=int(ns), norm=norm, progress=progress).reshape(shape)
            timings[f"direct/{r.name}/nside{ns}_s"] = time.perf_counter() - t0
        return out
    raise ValueError(f"engine must be 'harmonic' or 'direct', got {engine!r}")


def simulate(cfg: RunConfig, *, engine: str | None = None, progress: bool = False,
             pattern_dir: str | Path | None = None, comm=None) -> Products | None:
    """Run the configured simulation and co-add the maps (paper Sect. 2.4).

    Every detector of ``scan.detectors()`` sees the scan's beam centre with its own
    psi_pol added to psi (:mod:`.polarization`); one engine evaluates them all.  A
    polarized run (a polarized sky, or detectors at different psi_pol) also solves I, Q, U
    per region over all detectors and crossings (``Products.pol``).

    With an MPI communicator ``comm`` (mpi4py, size > 1) the rings are split in
    contiguous blocks over the ranks; each rank builds its own engine once and
    computes its rings; rank 0 gathers the streams, co-adds and returns the
    Products (the other ranks return None).  Every sample is computed exactly as
    in a serial run, so the products are the same.

    Parameters
    ----------
    cfg : RunConfig
        Resolved configuration.
    engine : {"harmonic", "direct"}, optional
        Overrides ``cfg.engine.kind``.
    progress : bool
        Show progress bars.
    pattern_dir : path, optional
        Where the reference pattern's GRASP files are written (default: a temporary directory).
    comm : mpi4py communicator, optional
        Distribute the rings over its ranks (see above).
    """
    engine = engine or cfg.engine.kind
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    geom = scan_from_config(cfg.scan)
    frames = geom.beam_frames(coord="G")
    pointing = frames_to_euler(frames)
    nside = cfg.output.nside
    pixel = pixel_of_pointing(pointing[..., 0], pointing[..., 1], nside)
    dets = cfg.scan.detectors()
    psi_pol = np.radians([d.psi_pol_deg for d in dets])
    timings["pointing_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    regions = build_regions(cfg.beam, pattern_dir)
    integrals = {r.name: region_integral(r) for r in regions}
    norm = float(sum(integrals.values()))
    fractions = {k: v / norm for k, v in integrals.items()}
    timings["pattern_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    sky = build_sky(cfg.sky)
    timings["sky_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    signals = _detector_signals(cfg, frames, pointing, psi_pol, sky, regions, engine=engine, norm=norm,
                                progress=progress, timings=timings, comm=comm)
    if signals is None:
        return None
    timings["signals_s"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    by_det = {d.name: {r.name: signals[r.name] if len(dets) == 1 else signals[r.name][i] for r in regions}
              for i, d in enumerate(dets)}
    maps, hits, pol = _bin_detectors(pixel, pointing[..., 2], psi_pol, by_det, nside,
                                     is_polarized(sky.polarized, psi_pol))
    timings["mapmaking_s"] = time.perf_counter() - t0
    log.info("simulated %d x %d samples x %d detector(s) with the %s engine%s", *geom.shape, len(dets), engine,
             " (polarized)" if pol is not None else "")
    return Products(pointing=pointing, pixel=pixel, signals=by_det[dets[0].name], maps=maps, hits=hits,
                    fractions=fractions, norm=norm, nside=nside, engine=engine, timings=timings, regions=regions,
                    lambda_deg=np.degrees(np.mod(geom.lambda0 + 2 * np.pi * np.arange(geom.n_spin) / geom.n_spin,
                                                 2 * np.pi)),
                    alpha_deg=float(cfg.scan.alpha_deg), detectors=[d.name for d in dets], psi_pol=psi_pol,
                    detector_signals=by_det, pol=pol)


def _detector_signals(cfg: RunConfig, frames: NDArray[np.float64], pointing: NDArray[np.float64],
                      psi_pol: NDArray[np.float64], sky: Sky, regions: Sequence[Region], *, engine: str, norm: float,
                      progress: bool, timings: dict[str, float], comm) -> dict[str, NDArray[np.float64]] | None:
    """Region -> streams (n_s, n_p), or (n_det, n_s, n_p) for several detectors; None on MPI ranks > 0.

    One detector is computed as it always was (its frames and pointing as they are when
    psi_pol = 0); several are stacked on a leading axis and computed by one engine.
    """
    size = 1 if comm is None else comm.Get_size()
    rank = 0 if comm is None else comm.Get_rank()
    n_s, n_p = pointing.shape[:2]
    blocks = np.array_split(np.arange(n_s), size)
    mine = slice(int(blocks[rank][0]), int(blocks[rank][-1]) + 1) if blocks[rank].size else slice(0, 0)
    if psi_pol.size == 1:
        fr, pt = detector_frames(frames[mine], float(psi_pol[0])), detector_pointing(pointing[mine], float(psi_pol[0]))
    else:
        fr = np.stack([detector_frames(frames[mine], float(q)) for q in psi_pol])
        pt = np.stack([detector_pointing(pointing[mine], float(q)) for q in psi_pol])
    axis = 0 if psi_pol.size == 1 else 1
    signals = compute_signals(fr, sky, regions, engine=engine, settings=harmonic_settings(cfg),
                              direct_nside=[r.direct_nside for r in cfg.region_engines()], norm=norm,
                              progress=progress and rank == 0, timings=timings, pointing=pt) if fr.size else \
        {r.name: np.zeros(pt.shape[:-1]) for r in regions}
    if comm is not None and size > 1:
        parts = comm.gather(signals, root=0)
        if rank != 0:
            return None
        signals = {r.name: np.concatenate([q[r.name] for q in parts], axis=axis) for r in regions}
        timings["mpi_ranks"] = float(size)
    return signals


def _bin_detectors(pixel: NDArray[np.int64], psi: NDArray[np.float64], psi_pol: NDArray[np.float64],
                   signals: dict[str, dict[str, NDArray[np.float64]]], nside: int, polarized: bool
                   ) -> tuple[dict[str, NDArray[np.float64]], NDArray[np.int64], PolMaps | None]:
    """Mean maps and hits over all detectors (``maps.binning``), and a polarized run's I, Q, U (``maps.pol_binning``).

    ``pixel`` and ``psi`` (radians, without psi_pol) are the shared beam centre's; detector i
    is seen at psi + ``psi_pol[i]``.
    """
    dets = list(signals)
    names = list(signals[dets[0]])
    if len(dets) == 1:
        maps, hits = coadd(pixel, signals[dets[0]], nside)
    else:
        maps, hits = coadd(np.broadcast_to(pixel, (len(dets), *pixel.shape)),
                           {r: np.stack([signals[d][r] for d in dets]) for r in names}, nside)
    if not polarized:
        return maps, hits, None
    pix = np.tile(pixel.ravel(), len(dets))
    ang = np.concatenate([psi.ravel() + q if q != 0.0 else psi.ravel() for q in psi_pol])
    streams = [np.concatenate([signals[d][r].ravel() for d in dets]) for r in names]
    ata, atd, _ = bin_pol_streams(pix, ang, streams, hp.nside2npix(nside))
    return maps, hits, PolMaps.solve(names, ata, atd)


def summary(products: Products) -> dict:
    """Per-region statistics of streams and maps (K), fractions, engine, timings (``summary.json``).

    The streams' statistics and ``gsc`` cover every detector; a run with several detectors adds
    ``detectors`` (their names) and counts all their samples in ``n_samples``; a polarized run
    adds the I, Q, U maps' statistics (:func:`~gsc_harmonic.pipeline.summary.pol_summary`).
    """
    sig = products.detector_signals or {"": products.signals}
    names = list(products.signals)
    streams = {n: stream_summary(_joined([s[n] for s in sig.values()])) for n in names}
    gsc_names = names[1:]
    gsc = _joined([sum(s[n] for n in gsc_names) for s in sig.values()]) if gsc_names else None
    head = {"engine": products.engine, "nside": products.nside, "n_samples": int(products.pixel.size) * len(sig)}
    if len(sig) > 1:
        head["detectors"] = list(sig)
    tail = {"pattern_integral": products.norm, "mpi_ranks": int(products.timings.get("mpi_ranks", 1)),
            "timings_s": products.timings}
    if gsc is not None:
        tail["gsc"] = {"regions": gsc_names, "stream_max_K": float(np.max(gsc)), "stream_min_K": float(np.min(gsc))}
    return run_summary(head, streams, products.maps, products.hits, products.nside, products.fractions, tail,
                       pol=products.pol)


def _joined(arrays: list[NDArray[np.float64]]) -> NDArray[np.float64]:
    """One array as it is; several concatenated (raveled)."""
    return arrays[0] if len(arrays) == 1 else np.concatenate([a.ravel() for a in arrays])
