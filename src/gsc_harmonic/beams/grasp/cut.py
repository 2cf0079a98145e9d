"""GRASP ``.cut`` polar and conical cuts: :class:`CutFile`, :func:`read_cut`, :func:`write_cut`.

The layout is in docs/file_formats.md.
"""
from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Optional, Sequence, Union

import numpy as np
from numpy.typing import NDArray

from .common import (GraspFormatError, ICOMP_NAMES, ICUT_NAMES, PathLike, power, _Lines, _REAL_FMT,
                     _atomic_write, _check_header_line, _format_field, _parse_real, _read_field_block,
                     _readonly)

__all__ = ['Cut', 'CutFile', 'read_cut', 'write_cut']

logger = logging.getLogger(__name__)


@dataclass(frozen=True, eq=False)
class Cut:
    """One cut of a ``.cut`` file.

    Parameters
    ----------
    header : str
        The cut's header text line.
    v_ini, v_inc : float
        First value and step of the cut variable V (degrees; theta' for ICUT = 1).
    v_num : int
        Number of points, >= 1.
    c : float
        The cut constant (degrees; the azimuth phi' for ICUT = 1).
    icomp, icut, ncomp : int
        Field components (:data:`ICOMP_NAMES`), cut type (1 polar, 2 conical),
        number of components (2 or 3).
    field : numpy.ndarray
        complex128, shape (ncomp, v_num).
    """

    header: str
    v_ini: float
    v_inc: float
    v_num: int
    c: float
    icomp: int
    icut: int
    ncomp: int
    field: NDArray[np.complex128]

    def __post_init__(self) -> None:
        _check_header_line(str(self.header), "Cut header")
        object.__setattr__(self, "header", str(self.header))
        for name in ("v_ini", "v_inc", "c"):
            val = float(getattr(self, name))
            if not np.isfinite(val):
                raise ValueError(f"Cut: {name.upper()} = {val} is not finite")
            object.__setattr__(self, name, val)
        for name in ("v_num", "icomp", "icut", "ncomp"):
            object.__setattr__(self, name, int(getattr(self, name)))
        if self.v_num < 1:
            raise ValueError(f"Cut: V_NUM = {self.v_num}; must be >= 1")
        if self.icomp not in ICOMP_NAMES:
            raise ValueError(f"Cut: unsupported ICOMP = {self.icomp} (supported: {sorted(ICOMP_NAMES)})")
        if self.icut not in ICUT_NAMES:
            raise ValueError(f"Cut: unsupported ICUT = {self.icut} (supported: {sorted(ICUT_NAMES)})")
        if self.ncomp not in (2, 3):
            raise ValueError(f"Cut: NCOMP = {self.ncomp}; must be 2 or 3")
        if self.icomp == 3 and self.ncomp != 2:
            raise ValueError(f"Cut: NCOMP = {self.ncomp} with ICOMP = 3; Ludwig-3 co/cx fields need NCOMP = 2")
        fld = np.asarray(self.field, dtype=np.complex128)
        if fld.shape != (self.ncomp, self.v_num):
            raise ValueError(f"Cut: field shape {fld.shape} is not (NCOMP={self.ncomp}, V_NUM={self.v_num})")
        if not np.all(np.isfinite(fld)):
            raise ValueError("Cut: field has NaN or inf values")
        object.__setattr__(self, "field", _readonly(fld))

    @property
    def v(self) -> NDArray[np.float64]:
        """Cut variable at the points, V_INI + V_INC k (degrees; theta' for ICUT = 1)."""
        return self.v_ini + self.v_inc * np.arange(self.v_num)

    def power(self) -> NDArray[np.float64]:
        """Power at the points, shape (v_num,)."""
        return power(self.field)


@dataclass(frozen=True, eq=False)
class CutFile:
    """A whole ``.cut`` file: its cuts in file order.

    Parameters
    ----------
    path : pathlib.Path or None
        Where it was read from.
    cuts : list of Cut
        The cuts.
    """

    path: Optional[Path]
    cuts: list[Cut]

    def __post_init__(self) -> None:
        if self.path is not None:
            object.__setattr__(self, "path", Path(self.path))
        object.__setattr__(self, "cuts", list(self.cuts))
        if not self.cuts:
            raise ValueError("CutFile: no cuts")

    def cut_sets(self) -> list[list[Cut]]:
        """Split the cuts into sets (e.g. frequencies).

        A new set starts at the first cut whose constant C (and type ICUT) already
        occurs in the current set, so a file with cuts at C = 0, 10, ..., 170 for two
        frequencies gives two sets of 18 cuts.
        """
        groups: list[list[Cut]] = [[]]
        seen: set[tuple[int, float]] = set()
        for cut in self.cuts:
            key = (cut.icut, round(cut.c, 9))
            if key in seen:
                groups.append([])
                seen = set()
            groups[-1].append(cut)
            seen.add(key)
        return groups


def _looks_like_cut_control(text: str) -> bool:
    toks = text.split()
    if len(toks) != 7:
        return False
    vals = [_parse_real(t) for t in toks[:4]]
    if any(v is None for v in vals):
        return False
    try:
        [int(t) for t in (toks[2],) + tuple(toks[4:])]
    except ValueError:
        return False
    return True


def _short_cut_error(src: _Lines, start: int, v_num: int, nval: int, what: str) -> Optional[GraspFormatError]:
    """If a cut's data run into the next cut's header, the error that says so."""
    for m in range(v_num):
        idx = start + m
        if idx >= len(src.lines):
            return src.error(src.eof_lineno, f"{what}: file ends after {m} of V_NUM = {v_num} points")
        toks = src.lines[idx].split()
        if len(toks) == nval and all(_parse_real(t) is not None for t in toks):
            continue
        if idx + 1 < len(src.lines) and _looks_like_cut_control(src.lines[idx + 1]):
            return src.error(idx + 1, f"{what}: only {m} of V_NUM = {v_num} points before what looks "
                                      f"like the header of the next cut")
        return None
    return None


def read_cut(path: PathLike) -> CutFile:
    """Read a GRASP ``.cut`` file (one or more cuts).

    Parameters
    ----------
    path : str or os.PathLike
        The file.

    Returns
    -------
    CutFile
        Every cut in file order (theta' nodes via :attr:`Cut.v`, degrees).

    Raises
    ------
    GraspFormatError
        On any malformed, truncated or unsupported content (including a cut with
        fewer than V_NUM points before the next cut or the end of the file); the
        message names the file and the line.
    """
    path = Path(path)
    src = _Lines(path)
    cuts: list[Cut] = []
    while True:
        src.skip_blank()
        if src.at_eof():
            break
        k = len(cuts) + 1
        hdr_lineno, header = src.next(f"header of cut {k}")
        what = f"cut {k} (header at line {hdr_lineno})"
        lineno, text = src.next(f"control line of {what}")
        toks = text.split()
        names = ["V_INI", "V_INC", "V_NUM", "C", "ICOMP", "ICUT", "NCOMP"]
        if len(toks) != 7:
            raise src.error(lineno, f"control line of {what}: expected 7 values ({' '.join(names)}), "
                                    f"found {len(toks)}: {text.strip()!r}")
        reals = {}
        for name, tok in zip(("V_INI", "V_INC", "C"), (toks[0], toks[1], toks[3])):
            val = _parse_real(tok)
            if val is None:
                raise src.error(lineno, f"control line of {what}: {name} = {tok!r} is not a number")
            if not np.isfinite(val):
                raise src.error(lineno, f"control line of {what}: {name} = {tok!r} is not finite")
            reals[name] = val
        ints = {}
        for name, tok in zip(("V_NUM", "ICOMP", "ICUT", "NCOMP"), (toks[2], toks[4], toks[5], toks[6])):
            try:
                ints[name] = int(tok)
            except ValueError:
                raise src.error(lineno, f"control line of {what}: {name} = {tok!r} is not an integer") from None
        if ints["V_NUM"] < 1:
            raise src.error(lineno, f"{what}: V_NUM = {ints['V_NUM']}; must be >= 1")
        if ints["V_NUM"] > 1 and reals["V_INC"] == 0.0:
            raise src.error(lineno, f"{what}: V_INC = 0 with V_NUM = {ints['V_NUM']} > 1: every point of the cut "
                                    f"would be at the same V = {reals['V_INI']:g} deg")
        if ints["ICOMP"] not in ICOMP_NAMES:
            raise src.error(lineno, f"{what}: unsupported ICOMP = {ints['ICOMP']} (supported: "
                                    + ", ".join(f"{a} = {b}" for a, b in ICOMP_NAMES.items()) + ")")
        if ints["ICUT"] not in ICUT_NAMES:
            raise src.error(lineno, f"{what}: unsupported ICUT = {ints['ICUT']} (supported: "
                                    + ", ".join(f"{a} = {b}" for a, b in ICUT_NAMES.items()) + ")")
        if ints["NCOMP"] not in (2, 3):
            raise src.error(lineno, f"{what}: NCOMP = {ints['NCOMP']}; must be 2 or 3")
        if ints["ICOMP"] == 3 and ints["NCOMP"] != 2:
            raise src.error(lineno, f"{what}: NCOMP = {ints['NCOMP']} with ICOMP = 3: Ludwig-3 co/cx fields "
                                    f"need NCOMP = 2")
        v_num, ncomp = ints["V_NUM"], ints["NCOMP"]
        start = src.pos
        try:
            fld = _read_field_block(src, v_num, ncomp, what)
        except GraspFormatError:
            short = _short_cut_error(src, start, v_num, 2 * ncomp, what)
            if short is not None:
                raise short from None
            raise
        cuts.append(Cut(header=header.rstrip(), v_ini=reals["V_INI"], v_inc=reals["V_INC"], v_num=v_num,
                        c=reals["C"], icomp=ints["ICOMP"], icut=ints["ICUT"], ncomp=ncomp, field=fld))
    if not cuts:
        raise src.error(max(len(src.lines), 1), "no cut found (empty file?)")
    logger.debug("read %s: %d cut(s)", path, len(cuts))
    return CutFile(path=path, cuts=cuts)


def write_cut(path: PathLike, cuts: Union[CutFile, Sequence[Cut]]) -> Path:
    """Write a ``.cut`` file atomically (temporary file in the same folder, then rename).

    Parameters
    ----------
    path : str or os.PathLike
        Destination.
    cuts : CutFile or sequence of Cut
        The cuts, written in order with 17 significant digits (exact round trip).

    Returns
    -------
    pathlib.Path
        ``path``.
    """
    path = Path(path)
    seq = cuts.cuts if isinstance(cuts, CutFile) else list(cuts)
    if not seq:
        raise ValueError("write_cut: no cuts to write")
    for k, cut in enumerate(seq):
        if not cut.header.strip():
            raise ValueError(f"write_cut: cut {k} has a blank header line (the reader skips blank lines)")
        if _looks_like_cut_control(cut.header):
            raise ValueError(f"write_cut: cut {k} header {cut.header!r} looks like a control line")

    def chunks() -> Iterable[str]:
        for cut in seq:
            yield cut.header + "\n"
            yield (f"{_REAL_FMT % cut.v_ini} {_REAL_FMT % cut.v_inc} {cut.v_num:d} {_REAL_FMT % cut.c} "
                   f"{cut.icomp:d} {cut.icut:d} {cut.ncomp:d}\n")
            yield _format_field(cut.field)

    _atomic_write(path, chunks())
    logger.debug("wrote %s (%d cut(s))", path, len(seq))
    return path

