"""GRASP ``.grd`` field grids (uv and theta-phi): :class:`GrdFile`, :func:`read_grd`, :func:`write_grd`.

The layout is in docs/file_formats.md.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Optional

import numpy as np
from numpy.typing import NDArray

from .common import (ICOMP_NAMES, IGRID_NAMES, PathLike, power, _Lines, _REAL_FMT, _atomic_write,
                     _check_header_line, _format_field, _read_field_block, _readonly)

__all__ = ['GrdSet', 'GrdFile', 'read_grd', 'write_grd']

logger = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class GrdSet:
    """One field set (beam or frequency) of a ``.grd`` file.

    Parameters
    ----------
    xs, ys, xe, ye : float
        Grid limits XS, YS, XE, YE in file units (uv: dimensionless; theta-phi:
        degrees, x = phi, y = theta), *before* the centre offset.
    nx, ny : int
        Number of columns (x) and rows (y), >= 1.
    klimit : int
        0: every node given; 1: each row gives a contiguous run of columns.
    ix, iy : int
        Set centre in units of the grid step (offset IX*DX, IY*DY of every node).
    field : numpy.ndarray
        complex128, shape (ncomp, ny, nx): ``field[c, j, i]`` is component c at node
        (x[i], y[j]); zero where ``mask`` is False.
    mask : numpy.ndarray
        bool, shape (ny, nx): True where the file gives the node.
    """

    xs: float
    ys: float
    xe: float
    ye: float
    nx: int
    ny: int
    klimit: int
    ix: int
    iy: int
    field: NDArray[np.complex128]
    mask: NDArray[np.bool_]

    def __post_init__(self) -> None:
        for name in ("xs", "ys", "xe", "ye"):
            val = float(getattr(self, name))
            if not np.isfinite(val):
                raise ValueError(f"GrdSet: {name.upper()} = {val} is not finite")
            object.__setattr__(self, name, val)
        for name in ("nx", "ny", "klimit", "ix", "iy"):
            object.__setattr__(self, name, int(getattr(self, name)))
        if self.nx < 1 or self.ny < 1:
            raise ValueError(f"GrdSet: NX = {self.nx}, NY = {self.ny}; both must be >= 1")
        if self.klimit not in (0, 1):
            raise ValueError(f"GrdSet: KLIMIT = {self.klimit}; must be 0 or 1")
        fld = np.asarray(self.field, dtype=np.complex128)
        if fld.ndim != 3 or fld.shape[1:] != (self.ny, self.nx):
            raise ValueError(f"GrdSet: field shape {fld.shape} is not (ncomp, NY={self.ny}, NX={self.nx})")
        if not np.all(np.isfinite(fld)):
            raise ValueError("GrdSet: field has NaN or inf values")
        mask = np.asarray(self.mask, dtype=bool)
        if mask.shape != (self.ny, self.nx):
            raise ValueError(f"GrdSet: mask shape {mask.shape} is not (NY={self.ny}, NX={self.nx})")
        if self.klimit == 0 and not mask.all():
            raise ValueError("GrdSet: KLIMIT = 0 requires every node to be given (mask all True)")
        for j in range(self.ny):
            cols = np.flatnonzero(mask[j])
            if cols.size and cols[-1] - cols[0] + 1 != cols.size:
                raise ValueError(f"GrdSet: row {j + 1} of the mask is not one contiguous run of columns")
        fld = np.where(mask[None, :, :], fld, 0.0)
        object.__setattr__(self, "field", _readonly(fld))
        object.__setattr__(self, "mask", _readonly(mask))

    @property
    def ncomp(self) -> int:
        """Number of field components."""
        return int(self.field.shape[0])

    @property
    def dx(self) -> float:
        """Grid step in x, (XE - XS) / (NX - 1); 0 when NX = 1."""
        return (self.xe - self.xs) / (self.nx - 1) if self.nx > 1 else 0.0

    @property
    def dy(self) -> float:
        """Grid step in y, (YE - YS) / (NY - 1); 0 when NY = 1."""
        return (self.ye - self.ys) / (self.ny - 1) if self.ny > 1 else 0.0

    @property
    def x(self) -> NDArray[np.float64]:
        """x of the node columns, XS + DX (i - 1) + IX DX, file units (u, or phi in degrees)."""
        return self.xs + self.dx * (np.arange(self.nx) + self.ix)

    @property
    def y(self) -> NDArray[np.float64]:
        """y of the node rows, YS + DY (j - 1) + IY DY, file units (v, or theta in degrees)."""
        return self.ys + self.dy * (np.arange(self.ny) + self.iy)

    def power(self) -> NDArray[np.float64]:
        """Power at the nodes, shape (ny, nx), zero where not given."""
        return power(self.field)


@dataclass(frozen=True, eq=False)
class GrdFile:
    """A whole ``.grd`` file.

    Parameters
    ----------
    path : pathlib.Path or None
        Where it was read from (None for one built in memory).
    header : list of str
        Header text lines before the ``++++`` line.
    ktype : int
        File type, always 1.
    icomp : int
        Field components (see :data:`ICOMP_NAMES`).
    ncomp : int
        Number of components per node, 2 (far field) or 3 (near field).
    igrid : int
        Grid type (see :data:`IGRID_NAMES`).
    sets : list of GrdSet
        The NSET field sets, in file order.
    """

    path: Optional[Path]
    header: list[str]
    ktype: int
    icomp: int
    ncomp: int
    igrid: int
    sets: list[GrdSet] = field(default_factory=list)

    def __post_init__(self) -> None:
        if self.path is not None:
            object.__setattr__(self, "path", Path(self.path))
        hdr = [str(h) for h in self.header]
        for h in hdr:
            _check_header_line(h, "GrdFile header line")
            if h.strip().startswith("++++"):
                raise ValueError(f"GrdFile header line {h!r} starts with '++++', which ends a header")
        object.__setattr__(self, "header", hdr)
        object.__setattr__(self, "sets", list(self.sets))
        if int(self.ktype) != 1:
            raise ValueError(f"GrdFile: KTYPE = {self.ktype}; only 1 is supported")
        if int(self.icomp) not in ICOMP_NAMES:
            raise ValueError(f"GrdFile: unsupported ICOMP = {self.icomp} (supported: {sorted(ICOMP_NAMES)})")
        if int(self.igrid) not in IGRID_NAMES:
            raise ValueError(f"GrdFile: unsupported IGRID = {self.igrid} (supported: {sorted(IGRID_NAMES)})")
        if int(self.ncomp) not in (2, 3):
            raise ValueError(f"GrdFile: NCOMP = {self.ncomp}; must be 2 or 3")
        if int(self.icomp) == 3 and int(self.ncomp) != 2:
            raise ValueError(f"GrdFile: NCOMP = {self.ncomp} with ICOMP = 3; Ludwig-3 co/cx fields need NCOMP = 2")
        if not self.sets:
            raise ValueError("GrdFile: at least one set (NSET >= 1) is required")
        for k, s in enumerate(self.sets):
            if not isinstance(s, GrdSet):
                raise TypeError(f"GrdFile: set {k} is a {type(s).__name__}, not a GrdSet")
            if s.ncomp != int(self.ncomp):
                raise ValueError(f"GrdFile: set {k} has {s.ncomp} components, NCOMP = {self.ncomp}")

    @property
    def nset(self) -> int:
        """Number of sets."""
        return len(self.sets)


def read_grd(path: PathLike) -> GrdFile:
    """Read a GRASP ``.grd`` field grid file.

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    GrdFile
        Header, codes and every set; node coordinates via :attr:`GrdSet.x`,
        :attr:`GrdSet.y` (file units: dimensionless for IGRID = 1, degrees for 7).

    Raises
    ------
    GraspFormatError
        On any malformed, truncated or unsupported content; the message names the
        file and the line.
    """
    path = Path(path)
    src = _Lines(path)
    header: list[str] = []
    while True:
        if src.at_eof():
            last = max(len(src.lines), 1)
            raise src.error(last, f"no line starting with '++++' ends the header "
                                  f"(reached end of file after {len(src.lines)} lines); not a GRASP .grd file?")
        lineno, text = src.next("header")
        if text.strip().startswith("++++"):
            break
        header.append(text.rstrip())

    lineno, (ktype,) = src.ints(["KTYPE"], "file type line")
    if ktype != 1:
        raise src.error(lineno, f"KTYPE = {ktype}: only KTYPE = 1 (field grid) is supported")
    lineno, (nset, icomp, ncomp, igrid) = src.ints(["NSET", "ICOMP", "NCOMP", "IGRID"], "grid control line")
    if nset < 1:
        raise src.error(lineno, f"NSET = {nset}: must be >= 1")
    if icomp not in ICOMP_NAMES:
        raise src.error(lineno, f"unsupported ICOMP = {icomp} (supported: "
                                + ", ".join(f"{k} = {v}" for k, v in ICOMP_NAMES.items()) + ")")
    if ncomp not in (2, 3):
        raise src.error(lineno, f"NCOMP = {ncomp}: must be 2 (far field) or 3 (near field)")
    if icomp == 3 and ncomp != 2:
        raise src.error(lineno, f"NCOMP = {ncomp} with ICOMP = 3: Ludwig-3 co/cx fields need NCOMP = 2")
    if igrid not in IGRID_NAMES:
        raise src.error(lineno, f"unsupported IGRID = {igrid} (supported: "
                                + ", ".join(f"{k} = {v}" for k, v in IGRID_NAMES.items()) + ")")
    centres = []
    for k in range(nset):
        _, (ix, iy) = src.ints(["IX", "IY"], f"centre line of set {k + 1}")
        centres.append((ix, iy))

    sets = []
    for k in range(nset):
        what = f"set {k + 1}"
        lim_lineno, (xs, ys, xe, ye) = src.reals(["XS", "YS", "XE", "YE"], f"{what} limits line")
        lineno, (nx, ny, klimit) = src.ints(["NX", "NY", "KLIMIT"], f"{what} size line")
        if nx < 1 or ny < 1:
            raise src.error(lineno, f"{what}: NX = {nx}, NY = {ny}; both must be >= 1")
        if klimit not in (0, 1):
            raise src.error(lineno, f"{what}: KLIMIT = {klimit}; must be 0 or 1")
        for name, n, lo, hi in (("X", nx, xs, xe), ("Y", ny, ys, ye)):
            if n > 1 and lo == hi:
                raise src.error(lim_lineno, f"{what}: {name}S = {name}E = {lo:g} with N{name} = {n} > 1 (line "
                                            f"{lineno}): zero grid step D{name} = 0 (every node on the same "
                                            f"{name.lower()})")
        fld = np.zeros((ncomp, ny, nx), dtype=np.complex128)
        mask = np.zeros((ny, nx), dtype=bool)
        for j in range(ny):
            row = f"{what}, row {j + 1} of {ny}"
            if klimit == 1:
                lineno, (is_, in_) = src.ints(["IS", "IN"], f"{row} limits")
                if in_ < 0:
                    raise src.error(lineno, f"{row}: IN = {in_} must be >= 0")
                if in_ > 0 and (is_ < 1 or is_ + in_ - 1 > nx):
                    raise src.error(lineno, f"{row}: columns IS = {is_} .. IS + IN - 1 = {is_ + in_ - 1} "
                                            f"outside 1..NX = {nx}")
            else:
                is_, in_ = 1, nx
            if in_ == 0:
                continue
            vals = _read_field_block(src, in_, ncomp, row)
            fld[:, j, is_ - 1:is_ - 1 + in_] = vals
            mask[j, is_ - 1:is_ - 1 + in_] = True
        ix, iy = centres[k]
        sets.append(GrdSet(xs=xs, ys=ys, xe=xe, ye=ye, nx=nx, ny=ny, klimit=klimit,
                           ix=ix, iy=iy, field=fld, mask=mask))
    src.skip_blank()
    if not src.at_eof():
        raise src.error(src.pos + 1, f"unexpected content after the last of NSET = {nset} sets: "
                                     f"{src.lines[src.pos].strip()[:60]!r} (wrong NX/NY/NSET?)")
    logger.debug("read %s: IGRID=%d ICOMP=%d NCOMP=%d, %d set(s)", path, igrid, icomp, ncomp, nset)
    return GrdFile(path=path, header=header, ktype=ktype, icomp=icomp, ncomp=ncomp, igrid=igrid, sets=sets)


def write_grd(path: PathLike, grd: GrdFile) -> Path:
    """Write a ``.grd`` file atomically (temporary file in the same folder, then rename).

    Parameters
    ----------
    path : str or os.PathLike
        Destination.
    grd : GrdFile
        Content; reals are written with 17 significant digits so that
        :func:`read_grd` returns the same float64 values.

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)

    def chunks() -> Iterable[str]:
        for h in grd.header:
            yield h + "\n"
        yield "++++\n"
        yield f"{grd.ktype:d}\n"
        yield f"{grd.nset:12d}{grd.icomp:12d}{grd.ncomp:12d}{grd.igrid:12d}\n"
        for s in grd.sets:
            yield f"{s.ix:12d}{s.iy:12d}\n"
        for s in grd.sets:
            yield (" ".join([_REAL_FMT] * 4) % (s.xs, s.ys, s.xe, s.ye)) + "\n"
            yield f"{s.nx:12d}{s.ny:12d}{s.klimit:12d}\n"
            for j in range(s.ny):
                if s.klimit == 1:
                    cols = np.flatnonzero(s.mask[j])
                    if cols.size:
                        is_, in_ = int(cols[0]) + 1, int(cols.size)
                    else:
                        is_, in_ = 1, 0
                    yield f"{is_:12d}{in_:12d}\n"
                else:
                    is_, in_ = 1, s.nx
                yield _format_field(s.field[:, j, is_ - 1:is_ - 1 + in_])

    _atomic_write(path, chunks())
    logger.debug("wrote %s (%d set(s))", path, grd.nset)
    return path

