"""Antenna patterns on their native GRASP grids, with bilinear interpolation of power and Stokes parameters.

The power J = |E1|^2 + |E2|^2 (+ |E3|^2) is formed at the grid **nodes** from the
file's field components and only then interpolated, bilinearly on the file's own
grid (Burigana et al. 2001, Sect. 3.1: "simple standard bilinear interpolation on
the pattern grid").  Complex fields are never interpolated.  Likewise the Stokes
parameters: I (= J), Q3, U3, V on the x co-polar Ludwig-3 basis are formed at the
nodes (:func:`gsc_harmonic.beams.stokes.field_stokes`; ICOMP = 3 with the co-polar
axis ``copol``, ICOMP = 1 and 2 converted), interpolated with the same cell and
weights as J, and only then turned to the local (e_theta, e_phi) basis,
Q + iU = exp(-2 i phi) (Q3 + iU3) (docs/conventions.md #30-#38).  So
``stokes(...)[0]`` is ``power(...)`` bit for bit.

Angles: beam-frame colatitude theta_bf and azimuth phi_bf in radians (see
:mod:`gsc_harmonic.beams.base`); degrees appear only in the files and in the
``*_deg`` arguments of the samplers.

* :class:`UVGridPattern` (GRASP IGRID = 1): bilinear in (u, v), u = sin(theta) cos(phi),
  v = sin(theta) sin(phi).
* :class:`ThetaPhiGridPattern` (IGRID = 7): bilinear in (theta, phi), periodic in phi.
* :class:`CutPattern` (``.cut`` polar cuts): the cuts unfolded onto theta >= 0
  (docs/conventions.md #9, paper footnote 3): cut phi' gives the half-plane phi = phi' from its
  theta' >= 0 side and the half-plane phi = phi' + 180 deg from its theta' <= 0 side
  (at theta = |theta'|); then bilinear in (theta, phi), periodic in phi.  The Ludwig-3
  Stokes need no sign change there; E_theta and E_phi both change sign, which leaves
  their Stokes unchanged.

A file's pattern records the file (``source``); errors about its data name it.
A uv grid's nodes beyond the unit circle u^2 + v^2 = 1 are not directions: a node
there with power above ``UV_OUTSIDE_REL`` of the grid's peak is an error (GRASP writes
zero fields there, which are accepted).  A polar table with data on one plane only
(a single polar cut, or one or two opposite azimuth columns) is treated as azimuthally
symmetric, with a logged warning (:mod:`gsc_harmonic.beams.grid_tables`).

At theta = 0 every azimuth of a polar table is the same direction (the beam
centre): the table's theta = 0 row is replaced by the mean of its values over
the azimuth nodes (for cuts: the mean of the cuts' theta' = 0 values), with a
logged warning when they disagree by more than 1e-6 relative; likewise a
theta = 180 deg row, and the rows of Q3, U3, V.

:mod:`gsc_harmonic.beams.grasp_sampling` writes analytic patterns onto GRASP grids.
"""
from __future__ import annotations

import logging
from pathlib import Path
from typing import Optional, Sequence, Union

import numpy as np
from numpy.typing import ArrayLike, NDArray

from .base import Pattern
from .grid_tables import _ANGLE_TOL, _Axis, _PolarTable, _bilinear, _check_power, _two_sided_half_planes
from .grasp import (
    IGRID_THETA_PHI,
    IGRID_UV,
    Cut,
    CutFile,
    GrdFile,
    PathLike,
    read_cut,
    read_grd,
)
from .stokes import check_copol, field_stokes, ludwig3_to_local

__all__ = [
    "UVGridPattern",
    "ThetaPhiGridPattern",
    "CutPattern",
    "pattern_from_grasp",
    "UV_OUTSIDE_REL",
]

logger = logging.getLogger(__name__)


_TWO_PI = 2.0 * np.pi
#: power (relative to the grid's peak) above which a uv node outside u^2 + v^2 <= 1 is an error:
#: -120 dB, far below any sidelobe and above the round-off of fields written as zero
UV_OUTSIDE_REL = 1e-12


# --------------------------------------------------------------------------- helpers


def _default_name(path: Optional[Path], set_index: int, nsets: int, fallback: str) -> str:
    base = path.name if path is not None else fallback
    return f"{base}[set {set_index}]" if nsets > 1 else base


def _label(name: str, source: PathLike | None) -> str:
    """What error messages call a pattern: its file (and its name, if another) when it has one, else its name."""
    if source is None:
        return name
    return str(source) if name == Path(source).name else f"{source} ({name})"


def _check_uv_inside(u: NDArray[np.float64], v: NDArray[np.float64], J: NDArray[np.float64], label: str) -> None:
    """Refuse uv nodes outside the unit circle whose power is not negligible (see :data:`UV_OUTSIDE_REL`)."""
    rho2 = u[None, :] ** 2 + v[:, None] ** 2
    peak = float(np.max(J)) if J.size else 0.0
    bad = (rho2 > 1.0 + 1e-9) & (J > UV_OUTSIDE_REL * peak)
    if np.any(bad):
        jj, ii = np.unravel_index(int(np.argmax(np.where(bad, J, -1.0))), J.shape)
        raise ValueError(f"{label}: {int(np.count_nonzero(bad))} uv node(s) outside the unit circle "
                         f"u^2 + v^2 <= 1 carry power (largest at u = {u[ii]:.6g}, v = {v[jj]:.6g}: J = "
                         f"{J[jj, ii]:.6g}, {J[jj, ii] / peak:.3g} of the peak); such nodes are not directions "
                         f"(only zero fields are accepted there)")


def _check_increasing(x: NDArray[np.float64], what: str, label: str) -> None:
    step = np.diff(x)
    if x.size >= 2 and not np.all(step > 0):
        raise ValueError(f"{label}: the {what} nodes are not strictly increasing (smallest step "
                         f"{float(np.min(step)):.6g}; a zero grid step?)")


def _pick_set(n: int, set_index: int, what: str) -> int:
    if not -n <= set_index < n:
        raise IndexError(f"{what}: set_index {set_index} out of range for {n} set(s)")
    return set_index % n


def _local(s: NDArray[np.float64], phi: NDArray[np.float64]) -> NDArray[np.float64]:
    """(I, Q3, U3, V) -> (I, Q, U, V) on the local basis at azimuth ``phi`` (radians), in place."""
    s[1], s[2] = ludwig3_to_local(s[1], s[2], phi)
    return s


def _stokes_stack(stokes3: Optional[ArrayLike], shape: tuple, name: str) -> Optional[NDArray[np.float64]]:
    """Ludwig-3 (Q3, U3, V) node arrays as float64 of shape (3, *shape), or None."""
    if stokes3 is None:
        return None
    st = np.array(stokes3, dtype=np.float64)
    if st.shape != (3,) + tuple(shape):
        raise ValueError(f"{name}: stokes3 shape {st.shape} is not (3, {', '.join(map(str, shape))})")
    if not np.all(np.isfinite(st)):
        raise ValueError(f"{name}: Stokes parameters have NaN or inf values")
    return st


# --------------------------------------------------------------------------- uv grid


class UVGridPattern(Pattern):
    """Pattern on a regular (u, v) node grid (GRASP IGRID = 1), bilinear in (u, v).

    Parameters
    ----------
    u, v : array_like
        Node coordinates, 1-D, strictly increasing (dimensionless direction cosines
        u = sin(theta) cos(phi), v = sin(theta) sin(phi)).
    J : array_like
        Power at the nodes, shape (len(v), len(u)): ``J[j, i]`` at (u[i], v[j]).
    name : str
        Description used in error messages.
    mask : array_like of bool, optional
        Shape of ``J``; False where a node has no data (a GRASP KLIMIT grid).  Cells
        with a missing corner are outside the coverage.
    stokes3 : array_like, optional
        Ludwig-3 (x co-polar) Q3, U3, V at the nodes, shape (3, len(v), len(u)), in the
        units of J; given, the pattern is polarized (:meth:`stokes`), else unpolarized.
    source : path, optional
        The file the grid was read from (named by errors about its data).

    Notes
    -----
    Nodes outside the unit circle u^2 + v^2 <= 1 must have zero power (below
    :data:`UV_OUTSIDE_REL` of the peak): they are not directions.
    Coverage: ``theta_min = 0`` and ``theta_max`` the largest theta whose whole
    circle (and every smaller one) lies in cells with all four corners given, and
    at most pi/2 (uv grids describe the forward hemisphere).  ``theta_breaks`` is
    empty: uv nodes do not lie on theta rings.
    """

    def __init__(self, u: ArrayLike, v: ArrayLike, J: ArrayLike, name: str = "uv grid",
                 mask: Optional[ArrayLike] = None, stokes3: Optional[ArrayLike] = None,
                 source: PathLike | None = None):
        label = _label(name, source)
        u = np.array(u, dtype=np.float64)
        v = np.array(v, dtype=np.float64)
        J = np.array(J, dtype=np.float64)
        if u.ndim != 1 or v.ndim != 1 or J.shape != (v.size, u.size):
            raise ValueError(f"{name}: J shape {J.shape} is not (len(v)={v.size}, len(u)={u.size})")
        if u.size < 2 or v.size < 2:
            raise ValueError(f"{name}: a uv grid needs at least 2 x 2 nodes, got {u.size} x {v.size}")
        mask = np.ones(J.shape, dtype=bool) if mask is None else np.array(mask, dtype=bool)
        if mask.shape != J.shape:
            raise ValueError(f"{name}: mask shape {mask.shape} differs from J shape {J.shape}")
        if not (np.all(np.isfinite(u)) and np.all(np.isfinite(v))):
            raise ValueError(f"{name}: non-finite node coordinates")
        J = np.where(mask, J, 0.0)
        _check_power(J, label)
        _check_increasing(u, "u (x)", label)
        _check_increasing(v, "v (y)", label)
        _check_uv_inside(u, v, J, label)
        st = _stokes_stack(stokes3, J.shape, name)
        self._stokes3 = None if st is None else np.where(mask[None], st, 0.0)
        self.polarized = st is not None
        self.name = name
        self.source = None if source is None else str(source)
        self._u = _Axis(u)
        self._v = _Axis(v)
        self.u, self.v, self.J, self.mask = u, v, J, mask
        # Coverage radius in the uv plane: distance from the origin to the nearest
        # point outside the union of usable cells (closed rectangles).
        r = min(u[-1], -u[0], v[-1], -v[0])
        usable = mask[:-1, :-1] & mask[1:, :-1] & mask[:-1, 1:] & mask[1:, 1:]
        if not usable.all():
            jj, ii = np.nonzero(~usable)
            du = np.maximum.reduce([u[ii], np.zeros(ii.size), -u[ii + 1]])
            dv = np.maximum.reduce([v[jj], np.zeros(jj.size), -v[jj + 1]])
            r = min(r, float(np.min(np.hypot(du, dv))))
        if r <= 0:
            raise ValueError(f"{label}: the grid (with its mask) does not contain the beam centre u = v = 0 "
                             f"inside a usable cell")
        self.theta_min = 0.0
        self.theta_max = float(np.arcsin(min(r, 1.0)))
        self.theta_breaks = np.zeros(0)

    @classmethod
    def from_grd(cls, grd: Union[GrdFile, PathLike], *, set_index: int = 0,
                 name: Optional[str] = None, copol: str = "x") -> "UVGridPattern":
        """Build from a ``.grd`` file (or a read :class:`GrdFile`) with IGRID = 1.

        Parameters
        ----------
        grd : GrdFile or path
            The grid file.
        set_index : int
            Which set (0-based) of a multi-set file.
        name : str, optional
            Defaults to the file name (with the set index when NSET > 1).
        copol : {"x", "y"}
            Co-polar axis of Ludwig-3 fields (ICOMP = 2, 3); E_theta, E_phi (ICOMP = 1)
            are referred to the node azimuth atan2(v, u) (0 at u = v = 0).
        """
        check_copol(copol)
        g = grd if isinstance(grd, GrdFile) else read_grd(grd)
        if g.igrid != IGRID_UV:
            raise ValueError(f"{g.path}: IGRID = {g.igrid}, not a uv grid (IGRID = {IGRID_UV})")
        k = _pick_set(g.nset, set_index, str(g.path))
        s = g.sets[k]
        u, v, J, mask = s.x, s.y, s.power(), s.mask
        nm = name or _default_name(g.path, k, g.nset, "uv grid")
        phi_nodes = np.mod(np.arctan2(v[:, None], u[None, :]), _TWO_PI)
        st = field_stokes(s.field, g.icomp, phi_nodes, copol, what=str(g.path))[1:]
        if s.nx > 1 and u[-1] < u[0]:
            u, J, mask, st = u[::-1], J[:, ::-1], mask[:, ::-1], st[:, :, ::-1]
        if s.ny > 1 and v[-1] < v[0]:
            v, J, mask, st = v[::-1], J[::-1, :], mask[::-1, :], st[:, ::-1, :]
        return cls(u, v, J, name=nm, mask=mask, stokes3=st, source=g.path)

    def _power(self, theta: NDArray[np.float64], phi: NDArray[np.float64]) -> NDArray[np.float64]:
        st = np.sin(np.clip(theta, 0.0, self.theta_max))
        uu = st * np.cos(phi)
        vv = st * np.sin(phi)
        i, s = self._u.locate(uu)
        j, t = self._v.locate(vv)
        return _bilinear(self.J, j, t, i, s)

    def _stokes(self, theta: NDArray[np.float64], phi: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._stokes3 is None:
            return super()._stokes(theta, phi)
        st = np.sin(np.clip(theta, 0.0, self.theta_max))
        i, s = self._u.locate(st * np.cos(phi))
        j, t = self._v.locate(st * np.sin(phi))
        out = np.stack([_bilinear(self.J, j, t, i, s)] + [_bilinear(c, j, t, i, s) for c in self._stokes3])
        return _local(out, phi)


# --------------------------------------------------------------------------- polar tables


class _PolarGridPattern(Pattern):
    """Common part of the (theta, phi) patterns: a :class:`_PolarTable`."""

    _table: _PolarTable

    def _set_table(self, table: _PolarTable, name: str, source: PathLike | None = None) -> None:
        self._table = table
        self.polarized = table.stokes is not None
        self.name = name
        self.source = None if source is None else str(source)
        self.theta_min = float(table.theta[0])
        self.theta_max = float(table.theta[-1])
        self.theta_breaks = table.theta.copy()

    @property
    def theta_nodes(self) -> NDArray[np.float64]:
        """Colatitude nodes (rad)."""
        return self._table.theta

    @property
    def phi_nodes(self) -> NDArray[np.float64]:
        """Azimuth nodes (rad, [0, 2 pi), sorted; the circle closes periodically)."""
        return self._table.phi

    @property
    def node_power(self) -> NDArray[np.float64]:
        """J at (theta_nodes, phi_nodes), shape (n_theta, n_phi), pole row averaged."""
        return self._table.table

    @property
    def node_stokes(self) -> Optional[NDArray[np.float64]]:
        """Ludwig-3 (x co-polar) Q3, U3, V at the nodes, shape (3, n_theta, n_phi); None if unpolarized."""
        return self._table.stokes

    def _power(self, theta: NDArray[np.float64], phi: NDArray[np.float64]) -> NDArray[np.float64]:
        return self._table(theta, phi)

    def _stokes(self, theta: NDArray[np.float64], phi: NDArray[np.float64]) -> NDArray[np.float64]:
        if self._table.stokes is None:
            return super()._stokes(theta, phi)
        return _local(self._table.stokes_at(theta, phi), phi)


class ThetaPhiGridPattern(_PolarGridPattern):
    """Pattern on a (theta, phi) node grid (GRASP IGRID = 7), bilinear in (theta, phi).

    Parameters
    ----------
    theta : array_like
        Colatitude nodes (rad), strictly increasing, >= 0.
    phi : array_like
        Azimuth nodes (rad), strictly increasing, covering the full circle either as
        [phi_0, phi_0 + 2 pi) (the circle closes with the step phi_0 + 2 pi - phi_last,
        which must not exceed the largest node step) or [phi_0, phi_0 + 2 pi] (the last
        column is the first one again; the two are averaged).
    J : array_like
        Power at the nodes, shape (len(theta), len(phi)).
    name : str
        Description used in error messages.
    stokes3 : array_like, optional
        Ludwig-3 (x co-polar) Q3, U3, V at the nodes, shape (3, len(theta), len(phi)),
        units of J; given, the pattern is polarized, else unpolarized.
    source : path, optional
        The file the grid was read from (named by errors about its data).

    Notes
    -----
    ``theta_min``, ``theta_max`` are the first and last theta nodes; ``theta_breaks``
    are the theta nodes.  If theta[0] = 0 the pole row is replaced by its mean.
    """

    def __init__(self, theta: ArrayLike, phi: ArrayLike, J: ArrayLike, name: str = "theta-phi grid",
                 stokes3: Optional[ArrayLike] = None, source: PathLike | None = None):
        label = _label(name, source)
        theta = np.array(theta, dtype=np.float64)
        phi = np.array(phi, dtype=np.float64)
        J = np.array(J, dtype=np.float64)
        if theta.ndim != 1 or phi.ndim != 1 or J.shape != (theta.size, phi.size):
            raise ValueError(f"{label}: J shape {J.shape} is not (len(theta)={theta.size}, len(phi)={phi.size})")
        if theta.size < 2 or not np.all(np.diff(theta) > 0):
            raise ValueError(f"{label}: theta nodes must be at least 2 and strictly increasing")
        if theta[0] < -_ANGLE_TOL or theta[-1] > np.pi + _ANGLE_TOL:
            raise ValueError(f"{label}: theta nodes [{np.degrees(theta[0]):.6g}, {np.degrees(theta[-1]):.6g}] deg "
                             f"outside [0, 180] deg")
        if phi.size > 1 and not np.all(np.diff(phi) > 0):
            raise ValueError(f"{label}: phi nodes must be strictly increasing")
        if phi.size > 1 and phi[-1] - phi[0] > _TWO_PI + _ANGLE_TOL:
            raise ValueError(f"{label}: phi nodes span more than 360 deg")
        st = _stokes_stack(stokes3, J.shape, label)
        half_planes = [(float(phi[m]), theta, J[:, m], None if st is None else st[:, :, m])
                       for m in range(phi.size)]
        self._set_table(_PolarTable(half_planes, label), name, source)

    @classmethod
    def from_grd(cls, grd: Union[GrdFile, PathLike], *, set_index: int = 0,
                 name: Optional[str] = None, copol: str = "x") -> "_PolarGridPattern":
        """Build from a ``.grd`` file (or a read :class:`GrdFile`) with IGRID = 7.

        x = phi and y = theta (degrees).  Rows (theta rings) not given completely
        under KLIMIT = 1 are left out: the coverage is the first run of complete rows.
        A grid with negative theta (theta in [-180, 180], phi in [0, 180)) is unfolded
        like polar cuts (see :class:`CutPattern`).

        Parameters
        ----------
        grd : GrdFile or path
            The grid file.
        set_index : int
            Which set (0-based) of a multi-set file.
        name : str, optional
            Defaults to the file name (with the set index when NSET > 1).
        copol : {"x", "y"}
            Co-polar axis of Ludwig-3 fields (ICOMP = 2, 3); E_theta, E_phi (ICOMP = 1)
            are referred to the column's azimuth x.
        """
        check_copol(copol)
        g = grd if isinstance(grd, GrdFile) else read_grd(grd)
        if g.igrid != IGRID_THETA_PHI:
            raise ValueError(f"{g.path}: IGRID = {g.igrid}, not a theta-phi grid (IGRID = {IGRID_THETA_PHI})")
        k = _pick_set(g.nset, set_index, str(g.path))
        s = g.sets[k]
        nm = name or _default_name(g.path, k, g.nset, "theta-phi grid")
        phi_deg, theta_deg, J = s.x, s.y, s.power()
        st = field_stokes(s.field, g.icomp, np.radians(phi_deg)[None, :], copol, what=str(g.path))[1:]
        full = s.mask.all(axis=1)
        if not full.any():
            raise ValueError(f"{_label(nm, g.path)}: no theta row of the grid is given completely")
        first = int(np.argmax(full))
        last = first
        while last + 1 < s.ny and full[last + 1]:
            last += 1
        if np.count_nonzero(full) != last - first + 1 or first > 0 or last < s.ny - 1:
            logger.info("%s: using the complete theta rows %d..%d of %d", nm, first + 1, last + 1, s.ny)
        rows = slice(first, last + 1)
        theta_deg, J, st = theta_deg[rows], J[rows], st[:, rows]
        if theta_deg.size > 1 and theta_deg[-1] < theta_deg[0]:
            theta_deg, J, st = theta_deg[::-1], J[::-1], st[:, ::-1]
        if phi_deg.size > 1 and phi_deg[-1] < phi_deg[0]:
            phi_deg, J, st = phi_deg[::-1], J[:, ::-1], st[:, :, ::-1]
        if np.min(theta_deg) < -1e-7:
            half_planes = []
            for m in range(phi_deg.size):
                half_planes += _two_sided_half_planes(theta_deg, float(phi_deg[m]), J[:, m], st[:, :, m])
            obj = cls.__new__(cls)
            obj._set_table(_PolarTable(half_planes, _label(nm, g.path)), nm, g.path)
            return obj
        return cls(np.radians(theta_deg), np.radians(phi_deg), J, name=nm, stokes3=st, source=g.path)


class CutPattern(_PolarGridPattern):
    """Pattern from GRASP polar cuts, unfolded onto theta >= 0 and bilinear in (theta, phi).

    Parameters
    ----------
    cuts : sequence of Cut
        Polar cuts (ICUT = 1) of one set: V = theta' (degrees, usually [-180, 180] or a
        sub-range symmetric about 0), C = phi' (degrees, usually [0, 180)).  Each cut
        gives the half-plane phi = phi' (theta = theta' >= 0) and the half-plane
        phi = phi' + 180 deg (theta = -theta' for theta' <= 0), docs/conventions.md #9.
    name : str
        Description used in error messages.
    copol : {"x", "y"}
        Co-polar axis of Ludwig-3 fields (ICOMP = 2, 3); E_theta, E_phi (ICOMP = 1) are
        referred to the cut's own (theta', phi') coordinates.
    source : path, optional
        The file the cuts were read from (named by errors and warnings about its data).

    Notes
    -----
    ``theta_max`` is the largest |theta'| covered on both sides by every cut (the
    theta nodes beyond it are dropped); ``theta_breaks`` are the theta nodes.  At
    theta = 0 every cut describes the beam centre: the node value there is the mean
    of the cuts' theta' = 0 values.  Two cuts with the same phi' are an error (a
    multi-frequency file: select a set with :meth:`from_cut`).  A single cut (one phi')
    is taken as an azimuthally symmetric beam: J(theta) is the mean of its two sides at
    every azimuth, with a logged warning naming the file.
    """

    def __init__(self, cuts: Sequence[Cut], name: str = "cuts", copol: str = "x",
                 source: PathLike | None = None):
        check_copol(copol)
        label = _label(name, source)
        cuts = list(cuts)
        if not cuts:
            raise ValueError(f"{label}: no cuts")
        seen: dict[float, int] = {}
        half_planes = []
        for n, cut in enumerate(cuts):
            if cut.icut != 1:
                raise ValueError(f"{label}: cut {n} has ICUT = {cut.icut}; only polar cuts (ICUT = 1) are supported")
            key = round(float(np.mod(cut.c, 360.0)), 9) % 360.0
            if key in seen:
                raise ValueError(f"{label}: cuts {seen[key]} and {n} have the same phi' = {cut.c:g} deg "
                                 f"(several sets in one file? use CutPattern.from_cut(..., set_index=...))")
            seen[key] = n
            if cut.v_num < 2:
                raise ValueError(f"{label}: cut {n} has V_NUM = {cut.v_num} < 2 points")
            st = field_stokes(cut.field, cut.icomp, np.radians(cut.c), copol, what=f"{label}: cut {n}")[1:]
            half_planes += _two_sided_half_planes(cut.v, cut.c, cut.power(), st)
        self._set_table(_PolarTable(half_planes, label), name, source)

    @classmethod
    def from_cut(cls, cuts: Union[CutFile, PathLike], *, set_index: int = 0,
                 name: Optional[str] = None, copol: str = "x") -> "CutPattern":
        """Build from a ``.cut`` file (or a read :class:`CutFile`).

        Parameters
        ----------
        cuts : CutFile or path
            The cut file.
        set_index : int
            Which cut set (0-based, see :meth:`CutFile.cut_sets`) of a file that
            holds several (e.g. frequencies).
        name : str, optional
            Defaults to the file name (with the set index when there are several).
        copol : {"x", "y"}
            Co-polar axis of Ludwig-3 fields (see the class).
        """
        cf = cuts if isinstance(cuts, CutFile) else read_cut(cuts)
        sets = cf.cut_sets()
        k = _pick_set(len(sets), set_index, str(cf.path))
        return cls(sets[k], name=name or _default_name(cf.path, k, len(sets), "cuts"), copol=copol, source=cf.path)


# --------------------------------------------------------------------------- dispatch


def pattern_from_grasp(path: PathLike, *, set_index: int = 0, name: Optional[str] = None,
                       copol: str = "x") -> Pattern:
    """Read a GRASP file into a pattern on its native grid.

    ``.grd`` with IGRID = 1 gives a :class:`UVGridPattern`, with IGRID = 7 a
    :class:`ThetaPhiGridPattern`; ``.cut`` gives a :class:`CutPattern`.  Other
    extensions are recognised by content (a line starting with ``++++`` means a grid).

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    set_index : int
        Which set (0-based) of a file holding several.
    name : str, optional
        Pattern name; defaults to the file name.
    copol : {"x", "y"}
        Co-polar axis of the file's Ludwig-3 fields (``beam.copol``; ICOMP = 2, 3).

    Returns
    -------
    Pattern
        Power and Stokes parameters interpolated bilinearly from the nodes (polarized).
    """
    check_copol(copol)
    path = Path(path)
    ext = path.suffix.lower()
    if ext not in (".grd", ".cut"):
        with open(path, "r", encoding="utf-8", errors="replace") as fh:
            ext = ".grd" if any(line.lstrip().startswith("++++") for line in fh) else ".cut"
        logger.debug("%s: recognised by content as %s", path, ext)
    if ext == ".cut":
        return CutPattern.from_cut(path, set_index=set_index, name=name, copol=copol)
    grd = read_grd(path)
    if grd.igrid == IGRID_UV:
        return UVGridPattern.from_grd(grd, set_index=set_index, name=name, copol=copol)
    if grd.igrid == IGRID_THETA_PHI:
        return ThetaPhiGridPattern.from_grd(grd, set_index=set_index, name=name, copol=copol)
    raise ValueError(f"{path}: IGRID = {grd.igrid} has no pattern class")  # pragma: no cover
