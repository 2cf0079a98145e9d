"""The ``[beam]``, ``[sky]``, ``[engine]``, ``[output]`` and ``[mission]`` sections, and :class:`RunConfig`.

Each section is a frozen dataclass whose ``__post_init__`` normalises and
checks its fields (:mod:`gsc_harmonic.config.checks`); :class:`RunConfig`
holds one of each (with :class:`~gsc_harmonic.config.scan_section.ScanConfig`)
and checks across sections.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import ClassVar, Sequence

from .checks import (ConfigError, _REGION_NAME_RE, _as_bool, _as_float, _as_int, _as_str, _check_choice,
                     _check_power_of_two, _check_range, _float_list, _int_list, _is_power_of_two, _set, _str_list,
                     _type_name)
from .choices import (COMPRESSIONS, COORDS, COPOL_AXES, DEFAULT_REGION_NAMES, ENGINE_KINDS, FILL_RULES,
                      FITS_SUFFIXES, GRASP_FILE_KEYS, GRASP_SUFFIXES, PATTERNS, POL_CONVENTIONS, PRECISIONS,
                      SKY_MIN_NSIDE, SKY_SOURCES, _is_fits_path)
from .scan_section import ScanConfig

__all__ = ["BeamConfig", "SkyConfig", "RegionEngineConfig", "EngineConfig", "OutputConfig", "MissionConfig",
           "RunConfig", "GALAXY_FWHM_ARCMIN", "GALAXY_MAX_NSIDE", "galaxy_min_nside"]


@dataclass(frozen=True)
class BeamConfig:
    """Antenna pattern and its split into regions of beam-frame colatitude.

    Parameters
    ----------
    pattern : str
        Built-in pattern: ``"reference"`` (the package's stand-in for the
        carrier-configuration pattern), ``"schematic"`` (paper Sect. 3.2) or
        ``"gaussian"`` (main beam only).
    main, intermediate, far : str
        Path to a user's GRASP file (``.grd`` grid or ``.cut`` polar cuts) for
        that region; ``""`` = use ``pattern`` there.  When loaded from a file,
        relative paths are resolved against the config file's directory
        (against the working directory for dicts and ``--set``); the resolved
        configuration stores absolute paths.  The key names the region, so a
        non-empty key must be one of ``region_names``.
    edges_deg : list of float
        Region boundaries in beam-frame colatitude, degrees, strictly
        increasing inside (0, 180).  Paper: [1.2, 5.0].
    region_names : list of str
        One label per region (``len(edges_deg) + 1``), unique identifiers;
        used as HDF5 dataset and FITS column names.
    apodise_deg : float
        Full width, degrees, of a smooth taper centred on each edge
        (0 = sharp split).  Neighbouring tapers must not overlap and each
        must stay inside (0, 180).
    gaussian_fwhm_arcmin : float
        FWHM of the Gaussian main beam, arcmin, > 0 (paper: ~33').
    ellipticity_axis_ratio : float
        Major/minor axis ratio of an elliptical main beam, >= 1 (1 = circular;
        the paper's Fig. 10 uses 1.3).
    ellipticity_angle_deg : float
        Orientation of the major axis, degrees from the beam frame's x axis
        toward its y axis.
    copol : str
        Co-polar axis, ``"x"`` (default) or ``"y"``, of the Ludwig-3 co/cx fields
        (GRASP ICOMP = 3, and the circular ICOMP = 2 built on them) in the files of
        ``main``, ``intermediate``, ``far``; for ``"y"`` the Stokes Q, U of the fields
        change sign (docs/conventions.md #30-#38).  The reference files are x
        co-polar whatever this key says.
    """

    _section: ClassVar[str] = "beam"

    pattern: str = "reference"
    main: str = ""
    intermediate: str = ""
    far: str = ""
    edges_deg: tuple[float, ...] = (1.2, 5.0)
    region_names: tuple[str, ...] = DEFAULT_REGION_NAMES
    apodise_deg: float = 0.0
    gaussian_fwhm_arcmin: float = 33.0
    ellipticity_axis_ratio: float = 1.0
    ellipticity_angle_deg: float = 0.0
    copol: str = "x"

    def __post_init__(self) -> None:
        s = self._section
        for name in ("pattern", "copol") + GRASP_FILE_KEYS:
            _set(self, name, _as_str(f"{s}.{name}", getattr(self, name)))
        _set(self, "edges_deg", _float_list(f"{s}.edges_deg", self.edges_deg))
        _set(self, "region_names", _str_list(f"{s}.region_names", self.region_names))
        for name in ("apodise_deg", "gaussian_fwhm_arcmin", "ellipticity_axis_ratio",
                     "ellipticity_angle_deg"):
            _set(self, name, _as_float(f"{s}.{name}", getattr(self, name)))

        _check_choice(f"{s}.pattern", self.pattern, PATTERNS)
        _check_choice(f"{s}.copol", self.copol, COPOL_AXES)
        for name in GRASP_FILE_KEYS:
            path = getattr(self, name)
            if path and not path.lower().endswith(GRASP_SUFFIXES):
                raise ConfigError("a GRASP file must end with .grd or .cut",
                                  key=f"{s}.{name}", value=path)

        edges = self.edges_deg
        for i, e in enumerate(edges):
            if not 0.0 < e < 180.0:
                raise ConfigError(f"element {i} = {e!r} must satisfy 0 < edge < 180",
                                  key=f"{s}.edges_deg", value=list(edges))
        if any(b <= a for a, b in zip(edges, edges[1:])):
            raise ConfigError("edges must be strictly increasing", key=f"{s}.edges_deg",
                              value=list(edges))

        names = self.region_names
        if len(names) != len(edges) + 1:
            raise ConfigError(
                f"need len(edges_deg) + 1 = {len(edges) + 1} names, got {len(names)}",
                key=f"{s}.region_names", value=list(names))
        for n in names:
            if not _REGION_NAME_RE.match(n):
                raise ConfigError(f"region name {n!r} must be an identifier "
                                  "(letters, digits, underscore)",
                                  key=f"{s}.region_names", value=list(names))
        if len(set(names)) != len(names):
            raise ConfigError("region names must be unique", key=f"{s}.region_names",
                              value=list(names))
        for name in GRASP_FILE_KEYS:
            if getattr(self, name) and name not in names:
                raise ConfigError(f"a file is given for region {name!r}, which is not in "
                                  f"beam.region_names {list(names)}",
                                  key=f"{s}.{name}", value=getattr(self, name))

        _check_range(f"{s}.apodise_deg", self.apodise_deg, 0.0)
        if self.apodise_deg > 0.0 and edges:
            half = 0.5 * self.apodise_deg
            gaps = [b - a for a, b in zip(edges, edges[1:])]
            if half >= edges[0] or half >= 180.0 - edges[-1] or any(
                self.apodise_deg >= g for g in gaps
            ):
                raise ConfigError(
                    "tapers [edge - w/2, edge + w/2] must lie inside (0, 180) and not "
                    f"overlap (edges_deg = {list(edges)})",
                    key=f"{s}.apodise_deg", value=self.apodise_deg)
        _check_range(f"{s}.gaussian_fwhm_arcmin", self.gaussian_fwhm_arcmin, 0.0,
                     lo_open=True)
        _check_range(f"{s}.ellipticity_axis_ratio", self.ellipticity_axis_ratio, 1.0)

    @property
    def n_regions(self) -> int:
        """Number of regions, ``len(edges_deg) + 1``."""
        return len(self.edges_deg) + 1

    @property
    def region_files(self) -> dict[str, str]:
        """GRASP file per region name, only for regions where one is given."""
        return {n: getattr(self, n) for n in GRASP_FILE_KEYS if getattr(self, n)}

    def region_bounds_deg(self) -> list[tuple[str, float, float]]:
        """``(name, theta_lo_deg, theta_hi_deg)`` of each region's nominal range."""
        bounds = (0.0,) + self.edges_deg + (180.0,)
        return [(n, bounds[i], bounds[i + 1]) for i, n in enumerate(self.region_names)]


#: ``sky.fwhm_arcmin``: smallest, and default (the paper's 1.2 deg, the calibrated sky), arcmin
GALAXY_FWHM_ARCMIN: tuple[float, float] = (10.0, 72.0)
#: largest ``sky.nside`` of galaxy30 / galaxy30_pol (model grid 2048: ~2.5 GiB and minutes to build)
GALAXY_MAX_NSIDE = 1024


def galaxy_min_nside(fwhm_arcmin: float) -> int:
    """Smallest nside whose band limit resolves a ``fwhm_arcmin`` smoothing as the default sky does.

    The Gaussian ``b_l = exp(-l (l + 1) sigma^2 / 2)`` at ``L = 3 nside - 1`` must be at most
    the default sky's (72 arcmin at nside 128: 2.98e-3), i.e. ``L (L + 1) FWHM^2 >= 383 x 384 x 72^2``.

    Parameters
    ----------
    fwhm_arcmin : float
        FWHM of the smoothing, arcmin, > 0.

    Returns
    -------
    int
        A power of two: 128 for 72 arcmin, 256 for 36, 512 for 18, 1024 for 10.
    """
    need = 383 * 384 * (GALAXY_FWHM_ARCMIN[1] / float(fwhm_arcmin)) ** 2
    nside = 1
    while (3 * nside - 1) * 3 * nside < need:
        nside *= 2
    return nside


@dataclass(frozen=True)
class SkyConfig:
    """Sky the radiometer observes (antenna temperature, K_RJ).

    Parameters
    ----------
    source : str
        ``"spot_ngp"``, ``"slab_ecliptic"``, ``"slab_galactic"`` (schematic
        skies of paper Sect. 3.2), ``"galaxy30"`` (synthetic 30 GHz Galaxy),
        ``"galaxy30_pol"`` (the same T with synchrotron-like Q, U),
        ``"cmb_pol"`` (a Gaussian CMB T, Q, U realisation, lensed Planck 2018
        LCDM) or a path ending ``.fits``, ``.fits.gz`` or ``.fit`` (a HEALPix map;
        relative paths are resolved like the GRASP files of :class:`BeamConfig`).
    coord : str
        Frame of a FITS map whose header has no COORDSYS: ``"G"``, ``"E"`` or
        ``"C"`` (lower case accepted and normalised to upper case).
    seed : int
        Seed of the synthetic Galaxy and of the CMB realisation, >= 0.
    nside : int
        HEALPix nside of the synthetic skies, a power of 2 (``cmb_pol``: band
        limit ``3 nside - 1``, at most 2000, the CMB tables' end).  At least
        16 for ``galaxy30``, ``galaxy30_pol`` (below it the band-limited Galaxy
        is negative for every seed; at 16 a seed whose map still dips below
        0 K is refused when the sky is built, from 32 every seed tested is
        positive: :mod:`gsc_harmonic.sky.galaxy`) and ``spot_ngp`` (below it
        the 5-degree spot holds no pixel); the slabs and ``cmb_pol`` from 1.
    pol_convention : str
        Q/U convention of a polarized FITS map whose header has no POLCCONV:
        ``"COSMO"`` (healpy's, the package's own; default) or ``"IAU"`` (U is
        negated on reading); a header's POLCCONV wins (upper-cased).
    cmb_r : float
        Tensor-to-scalar ratio of ``"cmb_pol"``, >= 0 (k = 0.05 Mpc^-1, n_t = 0).
    fill : str
        NaN, inf and ``UNSEEN`` pixels of a FITS sky: ``"none"`` (default:
        refused, the error names the file and the count), ``"mean"`` (each
        field's mean of its valid pixels) or ``"zero"`` (0 K); filled pixels
        are counted in the log.  A FITS-only option: an error for a built-in
        sky.
    fwhm_arcmin : float
        Gaussian smoothing (FWHM, arcmin) of ``galaxy30`` / ``galaxy30_pol``, in
        [10, 72]; default 72 (1.2 deg, the paper's Galaxy; the default sky is
        unchanged).  Below 72 the band limit must resolve it as the default sky
        does, ``(3 nside - 1) 3 nside FWHM^2 >= 383 x 384 x 72^2`` (about
        ``nside >= 128 x 72 / FWHM``: 10 arcmin needs nside 1024); the small-scale
        power law continues to ``3 nside - 1`` (:mod:`gsc_harmonic.sky.galaxy`,
        "Resolution").  Those two skies take ``sky.nside <= 1024``; an error for
        another sky unless 72.
    """

    _section: ClassVar[str] = "sky"

    source: str = "galaxy30"
    coord: str = "G"
    seed: int = 1234
    nside: int = 128
    pol_convention: str = "COSMO"
    cmb_r: float = 0.0
    fill: str = "none"
    fwhm_arcmin: float = GALAXY_FWHM_ARCMIN[1]

    def __post_init__(self) -> None:
        s = self._section
        _set(self, "fwhm_arcmin", _as_float(f"{s}.fwhm_arcmin", self.fwhm_arcmin))
        _set(self, "source", _as_str(f"{s}.source", self.source))
        _set(self, "fill", _as_str(f"{s}.fill", self.fill).lower())
        _set(self, "coord", _as_str(f"{s}.coord", self.coord).upper())
        _set(self, "seed", _as_int(f"{s}.seed", self.seed))
        _set(self, "nside", _as_int(f"{s}.nside", self.nside))
        _set(self, "pol_convention", _as_str(f"{s}.pol_convention", self.pol_convention).upper())
        _set(self, "cmb_r", _as_float(f"{s}.cmb_r", self.cmb_r))
        if self.source not in SKY_SOURCES and not _is_fits_path(self.source):
            raise ConfigError(
                "must be one of " + ", ".join(repr(c) for c in SKY_SOURCES)
                + " or a path ending " + "/".join(FITS_SUFFIXES),
                key=f"{s}.source", value=self.source)
        _check_choice(f"{s}.coord", self.coord, COORDS)
        _check_range(f"{s}.seed", self.seed, 0)
        _check_power_of_two(f"{s}.nside", self.nside)
        low, why = SKY_MIN_NSIDE.get(self.source, (1, ""))
        if self.nside < low:
            raise ConfigError(f"sky.source = {self.source!r} needs nside >= {low}: {why}", key=f"{s}.nside",
                              value=self.nside)
        _check_choice(f"{s}.pol_convention", self.pol_convention, POL_CONVENTIONS)
        _check_choice(f"{s}.fill", self.fill, FILL_RULES)
        _check_range(f"{s}.cmb_r", self.cmb_r, 0.0)
        # options of one kind of sky given for another would be silently ignored: refuse them
        if self.cmb_r != 0.0 and self.source != "cmb_pol":
            raise ConfigError(f"sets the tensor-to-scalar ratio of sky.source = \"cmb_pol\" only, but "
                              f"sky.source = {self.source!r}", key=f"{s}.cmb_r", value=self.cmb_r)
        if self.pol_convention != "COSMO" and self.source in SKY_SOURCES:
            raise ConfigError(f"applies to a FITS sky without POLCCONV only; the built-in sky {self.source!r} "
                              "is COSMO by construction", key=f"{s}.pol_convention", value=self.pol_convention)
        if self.fill != "none" and self.source in SKY_SOURCES:
            raise ConfigError(f"applies to a FITS sky's NaN/inf/UNSEEN pixels only; the built-in sky {self.source!r} "
                              "has none", key=f"{s}.fill", value=self.fill)
        self._check_galaxy_resolution()

    def _check_galaxy_resolution(self) -> None:
        """``sky.fwhm_arcmin`` in range and resolved by ``sky.nside`` (galaxy skies only); their nside cap."""
        s, lo, default = self._section, *GALAXY_FWHM_ARCMIN
        if self.source not in ("galaxy30", "galaxy30_pol"):
            if self.fwhm_arcmin != default:
                raise ConfigError(f"sets the smoothing of sky.source = \"galaxy30\" or \"galaxy30_pol\" only, but "
                                  f"sky.source = {self.source!r}", key=f"{s}.fwhm_arcmin", value=self.fwhm_arcmin)
            return
        _check_range(f"{s}.fwhm_arcmin", self.fwhm_arcmin, lo, default)
        if self.nside > GALAXY_MAX_NSIDE:
            raise ConfigError(f"sky.source = {self.source!r} takes nside <= {GALAXY_MAX_NSIDE} (its model grid is "
                              "2 nside; a finer sky: a FITS map)", key=f"{s}.nside", value=self.nside)
        need = galaxy_min_nside(self.fwhm_arcmin)
        if self.fwhm_arcmin < default and self.nside < need:
            raise ConfigError(f"sky.fwhm_arcmin = {self.fwhm_arcmin:g} needs sky.nside >= {need}: the band limit "
                              f"3 nside - 1 must resolve the smoothing as the default sky does (72 arcmin at nside "
                              "128)", key=f"{s}.nside", value=self.nside)

    @property
    def is_file(self) -> bool:
        """True when ``source`` is a FITS path rather than a built-in sky."""
        return self.source not in SKY_SOURCES


@dataclass(frozen=True)
class RegionEngineConfig:
    """Engine settings of one region, as handed to an engine.

    Parameters
    ----------
    name : str
        Region label.
    lmax : int
        Band limit of the sky and region expansions (harmonic engine).
    kmax : int
        Azimuthal band limit of the region's b_lm (harmonic engine),
        ``0 <= kmax <= lmax``.
    direct_nside : int
        HEALPix nside of the direct engine's pixel sum, a power of 2.
    """

    name: str
    lmax: int
    kmax: int
    direct_nside: int

    def __post_init__(self) -> None:
        key = f"engine[{self.name}]"
        _set(self, "name", _as_str(f"{key}.name", self.name))
        for n in ("lmax", "kmax", "direct_nside"):
            _set(self, n, _as_int(f"{key}.{n}", getattr(self, n)))
        _check_range(f"{key}.lmax", self.lmax, 1)
        _check_range(f"{key}.kmax", self.kmax, 0, self.lmax)
        _check_power_of_two(f"{key}.direct_nside", self.direct_nside)


@dataclass(frozen=True)
class EngineConfig:
    """Which engine computes the region streams, and its accuracy settings.

    Parameters
    ----------
    kind : str
        ``"harmonic"`` (ducc0 total convolution, production) or ``"direct"``
        (pixel-sum reference).
    epsilon : float
        Requested relative accuracy of the harmonic interpolation,
        ``1e-13 <= epsilon <= 1e-1``.
    precision : str
        ``"float64"`` or ``"float32"`` (half the memory; accuracy bottoms out
        near 1e-5).
    nthreads : int
        Threads for ducc0, >= 0; 0 = all cores.
    lmax, kmax, direct_nside : list of int
        One entry per region (checked against ``beam.region_names`` by
        :class:`RunConfig`): band limit, azimuthal band limit
        (``kmax <= lmax``) and the direct engine's nside (power of 2).
    """

    _section: ClassVar[str] = "engine"

    kind: str = "harmonic"
    epsilon: float = 1e-5
    precision: str = "float64"
    nthreads: int = 0
    lmax: tuple[int, ...] = (383, 383, 191)
    kmax: tuple[int, ...] = (8, 32, 64)
    direct_nside: tuple[int, ...] = (1024, 512, 64)

    def __post_init__(self) -> None:
        s = self._section
        _set(self, "kind", _as_str(f"{s}.kind", self.kind))
        _set(self, "epsilon", _as_float(f"{s}.epsilon", self.epsilon))
        _set(self, "precision", _as_str(f"{s}.precision", self.precision))
        _set(self, "nthreads", _as_int(f"{s}.nthreads", self.nthreads))
        for name in ("lmax", "kmax", "direct_nside"):
            _set(self, name, _int_list(f"{s}.{name}", getattr(self, name)))
        _check_choice(f"{s}.kind", self.kind, ENGINE_KINDS)
        _check_range(f"{s}.epsilon", self.epsilon, 1e-13, 1e-1)
        _check_choice(f"{s}.precision", self.precision, PRECISIONS)
        _check_range(f"{s}.nthreads", self.nthreads, 0)
        for i, lm in enumerate(self.lmax):
            if lm < 1:
                raise ConfigError(f"element {i} must be >= 1", key=f"{s}.lmax",
                                  value=list(self.lmax))
        for i, km in enumerate(self.kmax):
            if km < 0:
                raise ConfigError(f"element {i} must be >= 0", key=f"{s}.kmax",
                                  value=list(self.kmax))
            if i < len(self.lmax) and km > self.lmax[i]:
                raise ConfigError(f"element {i} exceeds engine.lmax[{i}] = {self.lmax[i]}",
                                  key=f"{s}.kmax", value=list(self.kmax))
        for i, ns in enumerate(self.direct_nside):
            if not _is_power_of_two(ns):
                raise ConfigError(f"element {i} must be a power of 2",
                                  key=f"{s}.direct_nside", value=list(self.direct_nside))

    def for_regions(self, names: Sequence[str]) -> list[RegionEngineConfig]:
        """Per-region settings, zipped with the region names.

        Raises
        ------
        ConfigError
            If a per-region list does not have one entry per name.
        """
        for name in ("lmax", "kmax", "direct_nside"):
            n = len(getattr(self, name))
            if n != len(names):
                raise ConfigError(
                    f"has {n} entries but there are {len(names)} regions {list(names)}",
                    key=f"{self._section}.{name}", value=list(getattr(self, name)))
        return [RegionEngineConfig(name=n, lmax=lm, kmax=km, direct_nside=ns)
                for n, lm, km, ns in zip(names, self.lmax, self.kmax, self.direct_nside)]


@dataclass(frozen=True)
class OutputConfig:
    """Products of a run.

    Parameters
    ----------
    nside : int
        HEALPix nside of the pointing pixels (matrix N) and co-added maps,
        a power of 2.  Paper: 32.
    directory : str
        Output directory (``""`` = none set; the CLI's ``--out`` overrides).
        Relative to the working directory of the run.
    overwrite : bool
        Replace a previous run in an existing non-empty directory: its files
        are removed first, and a directory holding other files is refused
        (docs/file_formats.md, "Run directory").
    figures : bool
        Write the PNG figures.
    """

    _section: ClassVar[str] = "output"

    nside: int = 32
    directory: str = ""
    overwrite: bool = False
    figures: bool = True

    def __post_init__(self) -> None:
        s = self._section
        _set(self, "nside", _as_int(f"{s}.nside", self.nside))
        _set(self, "directory", _as_str(f"{s}.directory", self.directory))
        _set(self, "overwrite", _as_bool(f"{s}.overwrite", self.overwrite))
        _set(self, "figures", _as_bool(f"{s}.figures", self.figures))
        _check_power_of_two(f"{s}.nside", self.nside)


@dataclass(frozen=True)
class MissionConfig:
    """Streaming of a full mission (``scan.preset = "planck"``, :func:`gsc_harmonic.pipeline.mission.run_mission`).

    Parameters
    ----------
    chunk_periods : int
        Pointing periods computed, written and committed per chunk, >= 1
        (memory per chunk ~ 0.3 GB per 24 one-hour periods at 32.5 Hz).
        Default ``24``.
    ring_set_reuse : bool
        Compute each pointing period's circle once and store the TOD as a ring
        set (n_periods, samples_per_spin); exact, and used only when the sample
        phases repeat (integer samples per spin and spins per period, stepped
        spin axis): otherwise the full time line is computed.  Default ``true``.
    write_tod : bool
        Write the signal streams to ``mission.h5`` (false: maps only).
        Default ``true``.
    tod_precision : str
        ``"float64"`` or ``"float32"`` signal datasets (the engine computes in
        float64 either way).  Default ``"float64"``.
    write_pointing : bool
        Also write theta, phi, psi (float64) and the pixel (int64) per sample.
        Default ``false``.
    compression : str
        HDF5 filter of the TOD datasets: ``"auto"`` (gzip for a time line, none
        for a ring set), ``"gzip"`` (level 1, with shuffle), ``"lzf"`` (with
        shuffle; h5py's filter, fast but not in every HDF5 reader) or
        ``"none"``.  A time line repeats every spin, which gzip's 32 kB window
        finds (~30x smaller); a ring set is already that compact, so gzip
        would only add time.  The mission deflates whole chunks with ISA-L
        (docs/file_formats.md), which HDF5's gzip filter reads.  Default ``"auto"``.
    """

    _section: ClassVar[str] = "mission"

    chunk_periods: int = 24
    ring_set_reuse: bool = True
    write_tod: bool = True
    tod_precision: str = "float64"
    write_pointing: bool = False
    compression: str = "auto"

    def __post_init__(self) -> None:
        s = self._section
        _set(self, "chunk_periods", _as_int(f"{s}.chunk_periods", self.chunk_periods))
        for name in ("ring_set_reuse", "write_tod", "write_pointing"):
            _set(self, name, _as_bool(f"{s}.{name}", getattr(self, name)))
        for name in ("tod_precision", "compression"):
            _set(self, name, _as_str(f"{s}.{name}", getattr(self, name)))
        _check_range(f"{s}.chunk_periods", self.chunk_periods, 1)
        _check_choice(f"{s}.tod_precision", self.tod_precision, PRECISIONS)
        _check_choice(f"{s}.compression", self.compression, COMPRESSIONS)


_SECTION_TYPES: dict[str, type] = {
    "scan": ScanConfig,
    "beam": BeamConfig,
    "sky": SkyConfig,
    "engine": EngineConfig,
    "output": OutputConfig,
    "mission": MissionConfig,
}


@dataclass(frozen=True)
class RunConfig:
    """A complete run: one instance of each section.

    ``RunConfig()`` is the paper's case.  Cross-section checks: the per-region
    lists of :class:`EngineConfig` have one entry per ``beam.region_names``.
    ``mission`` is read only with ``scan.preset = "planck"``.
    """

    scan: ScanConfig = field(default_factory=ScanConfig)
    beam: BeamConfig = field(default_factory=BeamConfig)
    sky: SkyConfig = field(default_factory=SkyConfig)
    engine: EngineConfig = field(default_factory=EngineConfig)
    output: OutputConfig = field(default_factory=OutputConfig)
    mission: MissionConfig = field(default_factory=MissionConfig)

    def __post_init__(self) -> None:
        for name, cls in _SECTION_TYPES.items():
            value = getattr(self, name)
            if not isinstance(value, cls):
                raise ConfigError(f"expected a {cls.__name__}, got {_type_name(value)}",
                                  key=name, value=value)
        self.engine.for_regions(self.beam.region_names)

    @property
    def region_names(self) -> tuple[str, ...]:
        """Labels of the regions, in order of increasing colatitude."""
        return self.beam.region_names

    def region_engines(self) -> list[RegionEngineConfig]:
        """Per-region engine settings (lmax, kmax, direct_nside) with their names."""
        return self.engine.for_regions(self.beam.region_names)

