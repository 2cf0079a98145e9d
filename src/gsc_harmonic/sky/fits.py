"""Read a user's HEALPix FITS map into a galactic :class:`~gsc_harmonic.sky.base.Sky`.

Everything a file can get wrong is checked here, at the boundary, and every
error names the file:

* **the file** -- it must be a regular file: a directory, a FIFO or a device is
  refused from its ``stat`` before anything opens it (opening a FIFO would wait
  for a writer forever);
* **the table** -- HDU 1 must be a binary table (healpy's layout): a file with an
  image only, or an image in HDU 1, is refused, and so is a table whose data the
  file does not hold in full (a truncated file) or whose column holds text;
* **pixelisation** -- the column must hold ``12 nside**2`` pixels; NEST files are
  reordered to RING by :func:`healpy.read_map` from the ``ORDERING`` keyword;
* **frame** -- ``COORDSYS`` in the header (``G``/``GALACTIC``, ``E``/``ECLIPTIC``,
  ``C``/``CELESTIAL``/``Q``/``EQUATORIAL``), else the ``coord`` argument; a header
  and an argument that disagree are an error, and so is a file with neither;
* **bad pixels** -- NaN, inf and ``UNSEEN`` pixels are an error unless a fill
  rule is asked for (``fill="mean"`` or ``fill="zero"``; the configuration's
  ``sky.fill``);
* **units** -- ``TUNIT<n>`` of the column read: ``K``, ``K_RJ``, ``mK``, ``uK``
  (or ``muK``), optionally with an ``_RJ`` suffix, case-insensitive; values are
  converted to kelvin.  Any other unit (``K_CMB`` included: this package works in
  Rayleigh-Jeans antenna temperature) is an error; a missing unit is taken as K
  with a logged warning.

Frame rotation
--------------
A galactic file gives a map-defined :class:`Sky` at the file's nside, pixel
values untouched.  An ecliptic or equatorial file is rotated to galactic in
harmonic space: ``a_lm = healpy.map2alm(map, lmax, iter)`` then
``healpy.Rotator(coord=[c, "G"]).rotate_alm`` (exact for a_lm up to ``lmax``),
and the result is an **a_lm-defined** Sky at that ``lmax``: both engines see
the identical rotated band-limited function (``Sky.map`` re-synthesises it
exactly at any nside).

The default band limit is ``lmax = 2 nside``, not ``3 nside - 1``: the iterated
HEALPix quadrature of ``map2alm`` is accurate only up to about ``2 nside``.
Measured for a map band-limited at 40 on nside 32 (``tests/test_sky.py``), the
largest pixel error of the re-synthesised galactic map, as a fraction of the
map's rms:

============  ==================  ==================
iterations    lmax = 2 nside      lmax = 3 nside - 1
============  ==================  ==================
3             4e-5 (E), 5e-4 (C)  1e-2
10 (default)  2e-10               5e-3
============  ==================  ==================

(the loss at ``3 nside - 1`` is spurious power aliased into
``2 nside < l < 3 nside``).  A map with real content above ``2 nside`` loses
it; pass ``lmax=3*nside-1`` to keep it, at that cost.  Ten iterations cost 20
extra transforms, done once per file.

Polarization (T, Q, U)
----------------------
``pol=True`` reads fields 0, 1, 2 of the table as T, Q, U (each converted to K
from its own ``TUNIT<n>``); ``pol="auto"`` does so when the table has at least
three fields and otherwise reads the intensity ``field`` alone; ``pol=False``
(the default) reads ``field`` alone, as before.  Polarization is never
switched on silently: the caller asks for it.  Conventions
(docs/conventions.md #21-#23):

* **Q, U sign** -- the package works in the HEALPix COSMO convention (healpy's).
  ``POLCCONV`` in the header (``COSMO`` or ``IAU``) says the file's; a file
  without one is taken in ``pol_convention`` if given, else in
  ``default_pol_convention`` (the configuration's ``sky.pol_convention``), else
  COSMO.  An ``IAU`` file has its U multiplied by -1 on reading (the two
  conventions count the polarization angle in opposite senses).  A header and
  a ``pol_convention`` argument that disagree are an error.
* **frame** -- a galactic file gives a map-defined (3, npix) Sky, pixel values
  untouched (after the unit, fill and U-sign steps).  An ecliptic or
  equatorial file is expanded with ``healpy.map2alm(pol=True)`` into T, E, B
  a_lm and the three are rotated with ``healpy.Rotator.rotate_alm`` (E and B
  rotate like scalars), so that Q and U come out expressed in the galactic
  local basis: the polarization angle at a point changes by the angle between
  the two frames' local meridians there.
* **errors** -- each names the file and the field: a table whose T, Q, U
  columns hold different numbers of values, ``pol=True`` on a table with
  fewer than three fields, a polarized-only option (``pol_convention``) for an
  intensity read, NaN/inf/``UNSEEN`` in any of T, Q, U without a fill rule
  (``fill`` applies to each field on its own: ``"mean"`` is that field's mean).
"""
from __future__ import annotations

import gzip
import logging
import os
import stat
from typing import Any, Literal, NamedTuple

import healpy as hp
from astropy.io import fits as afits
import numpy as np
from numpy.typing import NDArray

from .base import Sky
from .fits_header import POL_CONVENTIONS, normalise_coord, normalise_pol_convention, unit_to_kelvin

log = logging.getLogger(__name__)

__all__ = ["read_fits_sky", "check_fits_sky_file", "TableField", "normalise_coord", "unit_to_kelvin",
           "normalise_pol_convention", "POL_CONVENTIONS"]

#: names of the fields read by ``pol=True``
_TQU = ("T", "Q", "U")
#: FITS binary-table format letters of numbers a map column may hold (integers and reals)
_NUMERIC_TFORMS = frozenset("BIJKED")
_FITS_BLOCK = 2880  # bytes: a FITS file is made of such blocks
_FILE_KINDS = ((stat.S_ISDIR, "a directory"), (stat.S_ISFIFO, "a named pipe (FIFO)"),
               (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket"))


class _TableError(ValueError):
    """A table check's own finding (re-raised as a ValueError; astropy's errors are wrapped)."""


class TableField(NamedTuple):
    """One map field of a HEALPix table (HDU 1): column name, number of values, FITS format, full sky or not."""

    name: str
    n_values: int
    tform: str
    full_sky: bool


def _fill_bad(m: NDArray[np.float64], bad: NDArray[np.bool_], fill: str, source: str) -> NDArray[np.float64]:
    """Replace bad pixels by the mean of the good ones or by zero."""
    out = m.copy()
    if fill == "mean":
        if bad.all():
            raise ValueError(f"{source}: every pixel is NaN/inf/UNSEEN; cannot fill with the mean")
        out[bad] = float(np.mean(m[~bad]))
    elif fill == "zero":
        out[bad] = 0.0
    else:
        raise ValueError(f"fill must be 'mean', 'zero' or None, not {fill!r}")
    return out


def _require_regular_file(path: str, source: str) -> None:
    """Refuse a missing path and anything but a regular file, from ``os.stat`` (nothing is opened)."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise FileNotFoundError(f"{source}: no such file") from None
    except OSError as exc:
        raise OSError(f"{source}: cannot stat the file: {exc.strerror or exc}") from exc
    if stat.S_ISREG(st.st_mode):
        return
    kind = next((name for test, name in _FILE_KINDS if test(st.st_mode)), "not a regular file")
    error = IsADirectoryError if stat.S_ISDIR(st.st_mode) else OSError
    raise error(f"{source}: is {kind}; a FITS sky must be a regular file (a HEALPix map in a binary table)")


def _describe_hdu(hdu: Any) -> str:
    """``"a 2-D image of 20 x 10 values (PrimaryHDU)"`` or ``"an empty PrimaryHDU"``: what an HDU holds."""
    kind, naxis = type(hdu).__name__, int(hdu.header.get("NAXIS", 0) or 0)
    if isinstance(hdu, (afits.PrimaryHDU, afits.ImageHDU)):
        if naxis == 0:
            return f"an empty {kind} (no data)"
        dims = " x ".join(str(hdu.header.get(f"NAXIS{i}", "?")) for i in range(1, naxis + 1))
        return f"a {naxis}-D image of {dims} values ({kind})"
    return f"a {kind}"


def _truncation(path: str) -> str:
    """A note when the file's size is not whole FITS blocks or its gzip stream ends early (a cut copy), else ``""``."""
    if path.lower().endswith(".gz"):
        try:
            with gzip.open(path, "rb") as f:
                while f.read(1 << 20):
                    pass
        except (EOFError, OSError) as exc:
            return f"; its gzip stream is cut short or corrupt ({exc}): truncated?"
        return ""
    size = os.path.getsize(path)
    return (f"; the file's {size} bytes are not whole {_FITS_BLOCK}-byte FITS blocks: truncated?"
            if size % _FITS_BLOCK else "")


def _read_column(path: str, field: int, source: str) -> tuple[NDArray[np.float64], dict]:
    """Column ``field`` of a HEALPix FITS table (RING, float64, own copy) and its header (upper-case keys)."""
    try:
        raw, header_list = hp.read_map(path, field=field, h=True, nest=False, dtype=np.float64)
    except ValueError as exc:
        if "pixel number" in str(exc).lower():
            raise ValueError(
                f"{source}: invalid HEALPix map: the column does not hold 12*nside**2 pixels ({exc})"
            ) from exc
        raise ValueError(f"{source}: cannot read a HEALPix map from field {field}: {exc}") from exc
    except (OSError, EOFError, IndexError, KeyError, TypeError) as exc:
        raise ValueError(f"{source}: cannot read a HEALPix map from field {field} (truncated or corrupt file?): "
                         f"{exc}") from exc
    header = {str(k).upper(): v for k, v in header_list}
    m = np.array(raw, dtype=np.float64)  # native byte order, own copy
    if m.ndim != 1 or not hp.isnpixok(m.size):
        raise ValueError(f"{source}: invalid HEALPix map: {m.size} pixels is not 12*nside**2")
    nside = hp.npix2nside(m.size)
    if "NSIDE" in header and int(header["NSIDE"]) != nside:
        raise ValueError(f"{source}: header NSIDE={header['NSIDE']} but the column holds {m.size} pixels (nside {nside})")
    return m, header


def _frame_of(header: dict, coord: str | None, default_coord: str | None, source: str) -> str:
    """The map's frame: the header's COORDSYS, else ``coord``, else ``default_coord`` (see :func:`read_fits_sky`)."""
    frame_hdr = header.get("COORDSYS")
    frame_hdr = None if frame_hdr is None or str(frame_hdr).strip() == "" else str(frame_hdr)
    frame_arg = None if coord is None else normalise_coord(coord, what="coord argument")
    if frame_hdr is not None:
        try:
            frame = normalise_coord(frame_hdr, what="COORDSYS")
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from exc
        if frame_arg is not None and frame_arg != frame:
            raise ValueError(
                f"{source}: header COORDSYS={frame_hdr!r} disagrees with the coord argument {coord!r}"
            )
        if frame_arg is None and default_coord is not None and normalise_coord(default_coord) != frame:
            log.info("%s: header COORDSYS=%r used; default frame %r ignored", source, frame_hdr, default_coord)
        return frame
    if frame_arg is not None:
        return frame_arg
    if default_coord is not None:
        return normalise_coord(default_coord, what="default coord")
    raise ValueError(f"{source}: no COORDSYS in the header and no coord argument; cannot tell the frame")


def _is_partial(header: Any) -> bool:
    """Whether a HEALPix table header describes a partial sky (column 1 the pixel index)."""
    return (str(header.get("OBJECT", "")).strip().upper() == "PARTIAL"
            or str(header.get("INDXSCHM", "")).strip().upper() == "EXPLICIT")


def _unit_scale(header: dict, field: int, source: str) -> tuple[object, float]:
    """The column's TUNIT and its factor to K (1 with a warning when the header has none).

    ``field`` counts map fields: in a partial sky (``INDXSCHM = EXPLICIT``) column 1 is the
    pixel index, so map field ``field`` is column ``field + 2``.
    """
    column = field + (2 if _is_partial(header) else 1)
    unit = header.get(f"TUNIT{column}")
    if unit is None or str(unit).strip() == "":
        log.warning("%s: no TUNIT%d in the header; assuming K (RJ)", source, column)
        return unit, 1.0
    try:
        return unit, unit_to_kelvin(str(unit))
    except ValueError as exc:
        raise ValueError(f"{source}: {exc}") from exc


_TABLE_HINT = "a HEALPix map is a binary table in HDU 1 whose columns hold 12*nside**2 pixels (healpy.write_map)"


def _table_fields(path: str, source: str) -> list[TableField]:
    """The map fields of HDU 1 (a partial sky's pixel-index column left out), checked from the headers.

    HDU 1 must be a binary table whose data the file holds in full; a full-sky
    table's fields must hold ``12 nside**2`` values.  Only headers are read.
    """
    try:
        with afits.open(path, memmap=False, lazy_load_hdus=True) as hdul:
            try:
                hdu = hdul[1]
            except IndexError:
                raise _TableError(f"{source}: no HDU 1; the file holds only {_describe_hdu(hdul[0])}: "
                                  f"{_TABLE_HINT}{_truncation(path)}") from None
            if not isinstance(hdu, afits.BinTableHDU):
                raise _TableError(f"{source}: HDU 1 is {_describe_hdu(hdu)}, not a binary table: {_TABLE_HINT}")
            header = hdu.header
            partial = _is_partial(header)
            rows = int(header["NAXIS2"])
            out = [TableField(str(c.name), rows * int(getattr(c.format, "repeat", 1) or 1), str(c.format),
                              not partial) for c in hdu.columns]
            need = int(header["NAXIS1"]) * rows + int(header.get("PCOUNT", 0) or 0)
            start = int(hdul.fileinfo(1)["datLoc"])
            if not path.lower().endswith(".gz") and start + need > os.path.getsize(path):
                raise _TableError(f"{source}: truncated: HDU 1's table needs {need} bytes of data from byte {start}, "
                                  f"but the file ends at byte {os.path.getsize(path)}")
    except _TableError as exc:
        raise ValueError(str(exc)) from None
    except (OSError, EOFError, IndexError, KeyError, TypeError, AttributeError, ValueError) as exc:
        raise ValueError(f"{source}: not a readable FITS file ({type(exc).__name__}: {exc}); {_TABLE_HINT}") from exc
    out = out[1:] if partial else out
    if not out:
        raise ValueError(f"{source}: HDU 1 is a binary table without map columns: {_TABLE_HINT}")
    return out


def _check_field(fields: list[TableField], field: int, source: str) -> None:
    """Refuse a field index past the table's map fields, a column of text, a full sky without 12 nside**2 values."""
    if field >= len(fields):
        raise ValueError(f"{source}: field {field}: the table has {len(fields)} map field(s) "
                         f"({', '.join(f.name for f in fields)}), numbered from 0")
    f = fields[field]
    letter = f.tform.lstrip("0123456789")[:1].upper()
    if letter not in _NUMERIC_TFORMS:
        raise ValueError(f"{source}: field {field} (column {f.name!r}) has FITS format {f.tform!r}, not numbers "
                         "(a map column holds integers or reals: B, I, J, K, E, D)")
    if f.full_sky and not (f.n_values >= 12 and hp.isnpixok(f.n_values)):
        raise ValueError(f"{source}: invalid HEALPix map: field {field} (column {f.name!r}) holds {f.n_values} "
                         "values, not 12*nside**2 for an nside >= 1 (12, 48, 192, 768, ...)")


def check_fits_sky_file(path: str | os.PathLike) -> list[TableField]:
    """Check, from its ``stat`` and headers only, that ``path`` can be a HEALPix FITS sky.

    Parameters
    ----------
    path : str or os.PathLike
        The file (``sky.source``).

    Returns
    -------
    list of TableField
        The map fields of HDU 1 (name, number of values, FITS format, full
        sky or not); a partial sky's pixel-index column is left out.

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    IsADirectoryError, OSError
        If it is a directory, a FIFO, a device or a socket (refused before
        anything opens it: a FIFO would block).
    ValueError
        Not a FITS file, no binary table in HDU 1 (an image instead), a
        truncated file or a table without map columns.  Each message names
        the file.
    """
    path = os.fspath(path)
    source = f"FITS sky {path!r}"
    _require_regular_file(path, source)
    return _table_fields(path, source)


def _checked_pixels(m: NDArray[np.float64], fill: str | None, where: str) -> NDArray[np.float64]:
    """``m`` with its NaN/inf/UNSEEN pixels refused (``fill=None``) or filled (``"mean"``, ``"zero"``)."""
    bad = ~np.isfinite(m)
    bad[~bad] = hp.mask_bad(m[~bad])
    nbad = int(bad.sum())
    if nbad:
        if fill is None:
            raise ValueError(
                f"{where}: {nbad} of {m.size} pixels are NaN/inf/UNSEEN; to fill them set sky.fill = \"mean\" "
                "or \"zero\" (read_fits_sky: fill='mean' or fill='zero')"
            )
        m = _fill_bad(m, bad, fill, where)
        log.warning("%s: filled %d NaN/inf/UNSEEN pixels with fill=%r", where, nbad, fill)
    elif fill not in (None, "mean", "zero"):
        raise ValueError(f"fill must be 'mean', 'zero' or None, not {fill!r}")
    return m


def _pol_convention_of(header: dict, pol_convention: str | None, default_pol_convention: str | None,
                       source: str) -> str:
    """The file's Q/U convention: POLCCONV, else ``pol_convention``, else ``default_pol_convention``, else COSMO."""
    arg = None if pol_convention is None else normalise_pol_convention(pol_convention, what="pol_convention argument")
    hdr = header.get("POLCCONV")
    if hdr is not None and str(hdr).strip() != "":
        try:
            conv = normalise_pol_convention(str(hdr), what="POLCCONV")
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from exc
        if arg is not None and arg != conv:
            raise ValueError(f"{source}: header POLCCONV={hdr!r} disagrees with the pol_convention argument "
                             f"{pol_convention!r}")
        return conv
    if arg is not None:
        return arg
    if default_pol_convention is not None:
        return normalise_pol_convention(default_pol_convention, what="default pol_convention")
    return "COSMO"


def _read_tqu(path: str, source: str, fill: str | None,
              fields: list[TableField]) -> tuple[NDArray[np.float64], dict, list]:
    """T, Q, U (3, npix) in K from fields 0, 1, 2 (of ``fields``, HDU 1's), the table's header and the three units."""
    if len(fields) < 3:
        raise ValueError(f"{source}: field {len(fields)} ({_TQU[len(fields)]}): the table has {len(fields)} "
                         f"field(s) ({', '.join(f.name for f in fields)}); pol=True needs T, Q, U in fields 0, 1, 2")
    name0, n0 = fields[0].name, fields[0].n_values
    for i in (1, 2):
        if fields[i][1] != n0:
            raise ValueError(f"{source}: field {i} ({_TQU[i]}, {fields[i][0]!r}) holds {fields[i][1]} values but "
                             f"field 0 (T, {name0!r}) holds {n0}: T, Q, U columns must have the same length")
    maps, units, header = [], [], {}
    for i in range(3):
        where = f"{source}, field {i} ({_TQU[i]})"
        _check_field(fields, i, source)
        m, h = _read_column(path, i, where)
        header = header or h
        unit, scale = _unit_scale(h, i, where)
        maps.append(_checked_pixels(m, fill, where) * scale)
        units.append(unit)
    return np.stack(maps), header, units


def _to_galactic(m: NDArray[np.float64], frame: str, lmax: int | None, iter: int, source: str,
                 label: str) -> Sky:
    """Sky from a (npix,) T or (3, npix) T, Q, U map in ``frame``: as is if galactic, else rotated a_lm."""
    nside = hp.npix2nside(m.shape[-1])
    if frame == "G":
        log.info("%s: galactic map, nside %d", source, nside)
        return Sky(map=m, name=label)
    lmax_rot = 2 * nside if lmax is None else int(lmax)
    if lmax_rot < 0:
        raise ValueError(f"{source}: lmax must be >= 0, not {lmax}")
    if int(iter) < 0:
        raise ValueError(f"{source}: iter must be >= 0, not {iter}")
    pol = m.ndim == 2
    alm = hp.map2alm(m, lmax=lmax_rot, iter=int(iter), pol=pol, use_pixel_weights=False)
    # T, E, B are rotated together (E and B like scalars): Q, U come out in the galactic local basis
    alm = hp.Rotator(coord=[frame, "G"]).rotate_alm(np.asarray(alm), lmax=lmax_rot)
    log.info("%s: %s map, nside %d, rotated to galactic in harmonic space at lmax %d%s", source, frame, nside,
             lmax_rot, " (T, E, B)" if pol else "")
    return Sky(alm=alm, name=label)


def read_fits_sky(
    path: str | os.PathLike,
    *,
    coord: str | None = None,
    default_coord: str | None = None,
    field: int = 0,
    name: str | None = None,
    fill: Literal["mean", "zero"] | None = None,
    lmax: int | None = None,
    iter: int = 10,
    pol: bool | Literal["auto"] = False,
    pol_convention: str | None = None,
    default_pol_convention: str | None = None,
) -> Sky:
    """Read a HEALPix FITS map (T, or T, Q, U) as a galactic Sky in K.

    Parameters
    ----------
    path : str or os.PathLike
        FITS file with a HEALPix binary table in HDU 1 (as written by
        :func:`healpy.write_map`), RING or NEST (from the ``ORDERING`` keyword).
    coord : str, optional
        Frame of the map when the header has no ``COORDSYS``
        (``"G"``, ``"E"``, ``"C"`` or their long names).  If the header has one,
        ``coord`` must agree with it.
    default_coord : str, optional
        Frame used only when the header has no ``COORDSYS`` and ``coord`` is
        not given (a configuration's ``sky.coord``); a header that says
        otherwise wins, with a logged note.
    field : int
        Column of the table read as T (0-based) when not polarized; its unit is
        ``TUNIT<field+1>``.  Must be 0 when reading T, Q, U.
    name : str, optional
        Label of the Sky; defaults to the file name.
    fill : {"mean", "zero"} or None
        What to do with NaN, inf and ``UNSEEN`` pixels (of each field read).
        ``None`` (default): raise.  ``"mean"``: replace them by the mean of the
        field's valid pixels (in the file's frame, before rotation).
        ``"zero"``: replace them by 0 K.  The number of filled pixels is logged
        at WARNING level.
    lmax : int, optional
        Band limit of the harmonic rotation for E/C maps; default ``2 nside``
        (see the module docstring).  Ignored for galactic maps.
    iter : int
        Jacobi iterations of ``healpy.map2alm`` for E/C maps (default 10,
        see the module docstring).
    pol : bool or "auto"
        ``False`` (default): read ``field`` as T.  ``True``: read fields 0, 1, 2
        as T, Q, U (K_RJ).  ``"auto"``: T, Q, U when the table has at least three
        fields, else T alone.
    pol_convention : {"COSMO", "IAU"}, optional
        The file's Q/U convention when the header has no ``POLCCONV``; must
        agree with it otherwise.  A polarized-only option: an error for an
        intensity read.
    default_pol_convention : {"COSMO", "IAU"}, optional
        Convention used only when neither the header nor ``pol_convention``
        says (a configuration's ``sky.pol_convention``); default COSMO.
        Ignored for an intensity read.

    Returns
    -------
    Sky
        Galactic frame, K_RJ; polarized (T, Q, U in the COSMO convention) when
        T, Q, U were read.  Map-defined at the file's nside for a galactic
        file; a_lm-defined at ``lmax`` (default ``2 nside``) for an
        ecliptic/equatorial file (see the module docstring).

    Raises
    ------
    FileNotFoundError
        If ``path`` does not exist.
    IsADirectoryError, OSError
        If ``path`` is a directory, a FIFO, a device or a socket (refused from
        its ``stat``, before it is opened: :func:`check_fits_sky_file`).
    ValueError
        Not a FITS file, no binary table in HDU 1 (e.g. an image), a truncated
        file, a column of text, invalid pixel count, unreadable table, missing or conflicting frame or
        polarization convention, bad pixels without a fill rule, unsupported
        unit, T, Q, U columns of different lengths, fewer than three fields for
        ``pol=True``, a polarized-only option for an intensity read.  Each
        message names the file (and, for T, Q, U, the field).
    """
    path = os.fspath(path)
    source = f"FITS sky {path!r}"
    if not isinstance(field, (int, np.integer)) or isinstance(field, bool) or field < 0:
        raise ValueError(f"{source}: field must be a non-negative int, not {field!r}")
    if pol not in (True, False, "auto"):
        raise ValueError(f"{source}: pol must be True, False or 'auto', not {pol!r}")
    fields = check_fits_sky_file(path)  # a regular file holding a HEALPix table, from stat and headers only
    if pol == "auto":
        n_fields = len(fields)
        pol = n_fields >= 3
        if not pol and pol_convention is not None:
            raise ValueError(f"{source}: field {field} (T): pol_convention={pol_convention!r} is a polarized-only "
                             f"option, but the table has {n_fields} field(s), not T, Q, U")
    label = name if name is not None else os.path.basename(path)
    if not pol:
        if pol_convention is not None:
            raise ValueError(f"{source}: field {field} (T): pol_convention={pol_convention!r} is a polarized-only "
                             "option; pass pol=True to read T, Q, U")
        _check_field(fields, int(field), source)
        m, header = _read_column(path, int(field), source)
        frame = _frame_of(header, coord, default_coord, source)
        unit, scale = _unit_scale(header, int(field), source)
        m = _checked_pixels(m, fill, source) * scale
        log.info("%s: intensity field %d, unit %s", source, field, unit)
        return _to_galactic(m, frame, lmax, iter, source, label)
    if field != 0:
        raise ValueError(f"{source}: field={field}: with pol=True the fields are 0, 1, 2 (T, Q, U)")
    tqu, header, units = _read_tqu(path, source, fill, fields)
    frame = _frame_of(header, coord, default_coord, source)
    conv = _pol_convention_of(header, pol_convention, default_pol_convention, source)
    if conv == "IAU":
        tqu[2] *= -1.0  # IAU -> COSMO (docs/conventions.md #22)
    log.info("%s: T, Q, U (units %s), %s convention read as COSMO", source, units, conv)
    return _to_galactic(tqu, frame, lmax, iter, source, label)
