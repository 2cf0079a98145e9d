"""Write a paper run's products to its output directory (docs/file_formats.md), every file atomically."""
from __future__ import annotations

import logging
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from .._version import __version__
from ..analysis.gsc_spectra import map_spectra
from ..analysis.pol_spectra import observed_iqu, pol_map_spectra
from ..analysis.spectra import galactic_cut_mask, observed
from ..analysis.rings import circle_mode_sets, gsc_stream, representative_rings, white_noise_mode_levels
from ..beams.composite import PiecewisePattern
from ..config import RunConfig, config_to_toml
from ..io.atomic import atomic_path, write_json, write_text
from ..io.maps_fits import write_iqu_maps_fits, write_maps_fits
from ..io.run_manifest import begin_run, finish_run, run_identity
from ..io.tod_h5 import write_detector_tod_h5, write_tod_h5
from ..plots import (circle_latitude_axis, plot_circle_modes, plot_coadded_maps, plot_gsc_spectra, plot_pattern_cuts,
                     plot_pol_maps, plot_pol_spectra,
                     plot_pattern_sphere, plot_ring_streams, plot_scan_view)
from .paper_run import Products, summary

log = logging.getLogger(__name__)

__all__ = ["write_run"]


def write_run(out_dir: str | Path, cfg: RunConfig, products: Products, *, figures: bool = True) -> dict[str, Path]:
    """Write ``run.json``, ``config.toml``, ``tod.h5``, ``maps.fits``, ``summary.json`` and ``figures/``.

    ``tod.h5`` has one detector's layout or one group per detector, ``maps.fits`` the mean
    maps or, for a polarized run, I, Q, U per region (docs/file_formats.md).  The figures
    show the first detector's streams and the mean maps.

    Each file goes to a temporary name in ``out_dir`` and is renamed when
    complete, so an interrupted run leaves no truncated file.  The manifest
    ``run.json`` is written first with ``"status": "incomplete"`` and last with
    ``"complete"`` and the files' list (docs/file_formats.md, "Run directory"), so a
    directory whose run failed or was interrupted is marked so.  What ``out_dir`` held
    before is the caller's concern (:func:`gsc_harmonic.io.run_dir.prepare_run_dir`).

    Returns
    -------
    dict
        Logical name -> path written (``run.json`` not included).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    manifest = begin_run(out, "paper", run_identity(cfg))
    toml_text = config_to_toml(cfg)
    paths: dict[str, Path] = {}
    paths["config"] = write_text(out / "config.toml", toml_text)
    attrs = {"units": "K", "coord": "G", "nside": products.nside, "engine": products.engine,
             "package_version": __version__, "config": toml_text}
    paths["tod"] = _write_tod(out / "tod.h5", products, attrs)
    header = [("ENGINE", products.engine, "convolution engine")]
    if products.pol is None:
        paths["maps"] = write_maps_fits(out / "maps.fits", products.maps, products.hits, nside=products.nside,
                                        coord="G", extra_header=header)
    else:
        paths["maps"] = write_iqu_maps_fits(out / "maps.fits", products.pol.maps, products.hits, nside=products.nside,
                                            rcond_threshold=products.pol.rcond_threshold, coord="G",
                                            extra_header=header)
    summ = summary(products)
    summ["package_version"] = __version__
    paths["summary"] = write_json(out / "summary.json", summ)
    if figures:
        paths.update(_write_figures(out / "figures", products))
    finish_run(out, manifest, paths.values())
    log.info("wrote %s", ", ".join(str(v) for v in paths.values()))
    return paths


def _write_tod(path: Path, products: Products, attrs: dict) -> Path:
    """``tod.h5``: one detector in the layout of one (psi includes its psi_pol), several per detector."""
    if len(products.detector_signals) <= 1:
        p = products.detector_pointing(0)
        return write_tod_h5(path, theta=p[..., 0], phi=p[..., 1], psi=p[..., 2], pixel=products.pixel,
                            signals=products.signals, attrs=attrs)
    pointing, det_attrs = {}, {}
    for i, d in enumerate(products.detector_signals):
        p = products.detector_pointing(i)
        pointing[d] = {"theta": p[..., 0], "phi": p[..., 1], "psi": p[..., 2], "pixel": products.pixel}
        det_attrs[d] = {"psi_pol": float(products.psi_pol[i]), "units": "K"}
    return write_detector_tod_h5(path, pointing=pointing, signals=products.detector_signals, attrs=attrs,
                                 detector_attrs=det_attrs)


def _save(fig, path: Path) -> Path:
    with atomic_path(path, suffix=".png") as tmp:
        fig.savefig(tmp, dpi=120, format="png")
    plt.close(fig)
    return path


def _write_figures(fig_dir: Path, products: Products) -> dict[str, Path]:
    """The paper's figures from this run (Figs. 3-9 equivalents), each from the run's own numbers."""
    fig_dir.mkdir(parents=True, exist_ok=True)
    n_s, n_p = products.pixel.shape
    rings = representative_rings(n_s)
    lam = products.lambda_deg if products.lambda_deg is not None else 360.0 * np.arange(n_s) / n_s
    out: dict[str, Path] = {}
    if n_p < 2:
        log.info("circles of %d sample: no Fourier-mode or scan-view figure", n_p)
    if products.regions:
        regs = products.regions
        pattern = PiecewisePattern([r.pattern for r in regs], [r.theta_hi for r in regs[:-1]],
                                   name="pattern as integrated") if all(r.taper is None for r in regs) \
            else regs[-1].pattern
        out["fig_pattern_sphere"] = _save(plot_pattern_sphere(pattern, nside=128), fig_dir / "pattern_sphere.png")
        out["fig_pattern_cuts"] = _save(plot_pattern_cuts(pattern), fig_dir / "pattern_cuts.png")
    out["fig_streams"] = _save(plot_ring_streams(products.signals, rings, lambda_deg=lam),
                               fig_dir / "ring_streams.png")
    if len(products.signals) > 1 and n_p >= 2:  # a circle's Fourier modes need two samples on it
        gsc = gsc_stream(products.signals)
        out["fig_fourier"] = _save(plot_circle_modes(circle_mode_sets(gsc, rings, lam),
                                                     white_noise_mode_levels(n_p)), fig_dir / "fourier_modes.png")
    if products.alpha_deg is not None and n_p >= 2:  # circles of one sample span no latitude
        out["fig_scan_view"] = _save(plot_scan_view(products.signals, lam,
                                                    circle_latitude_axis(n_p, products.alpha_deg)),
                                     fig_dir / "scan_view.png")
    out["fig_maps"] = _save(plot_coadded_maps(products.maps, hits=products.hits), fig_dir / "coadded_maps.png")
    if len(products.signals) > 1 and _seen_beyond_cut(observed(next(iter(products.maps.values()))), products.nside):
        spectra, refs, cmb = map_spectra(products.maps, b_min_deg=_B_CUT_DEG).pairs()
        out["fig_spectra"] = _save(plot_gsc_spectra(spectra, refs, cmb=cmb), fig_dir / "gsc_spectra.png")
    if products.pol is not None:  # a polarized run: Q, U, P maps and EE/BB against the CMB and white noise
        pol_maps = products.pol.maps
        out["fig_pol_maps"] = _save(plot_pol_maps(pol_maps), fig_dir / "pol_maps.png")
        if _seen_beyond_cut(observed_iqu(next(iter(pol_maps.values()))), products.nside):
            pol_set = pol_map_spectra(pol_maps, b_min_deg=_B_CUT_DEG, noise_receivers=(len(products.detectors),))
            out["fig_pol_spectra"] = _save(plot_pol_spectra(*pol_set.pairs("d_ell")), fig_dir / "pol_spectra.png")
    return out


#: galactic cut of the spectra figures' second set, degrees of |b|
_B_CUT_DEG = 30.0


def _seen_beyond_cut(seen: np.ndarray, nside: int) -> bool:
    """Whether a pixel at |b| >= ``_B_CUT_DEG`` holds data (a scan of a few samples may observe none: no spectra)."""
    if np.any(seen & galactic_cut_mask(nside, _B_CUT_DEG)):
        return True
    log.info("no pixel observed at |b| >= %g deg: no spectra figure", _B_CUT_DEG)
    return False
