"""Node tables of the GRASP patterns and their bilinear interpolation (used by :mod:`gsc_harmonic.beams.gridded`).

A polar table holds the power J on theta nodes x azimuth nodes (radians), periodic
in azimuth, and optionally the Ludwig-3 Stokes parameters Q3, U3, V on the same
nodes (docs/conventions.md #30-#38): every component is interpolated
bilinearly on the same cell with the same weights, so I is J exactly.

Angles are radians here; the files' degrees are converted by the callers.
"""
from __future__ import annotations

import logging
from typing import Optional, Sequence

import numpy as np
from numpy.typing import NDArray

__all__ = []  # helpers of beams.gridded only

logger = logging.getLogger(__name__)

_TWO_PI = 2.0 * np.pi
_ANGLE_TOL = 1e-9  # rad: nodes closer than this are the same node
_REL_TOL = 1e-6  # relative disagreement of coincident nodes that is logged

#: a half-plane of a polar table: azimuth (rad), theta nodes (rad, increasing), J profile, optional (3, n) Stokes
_HalfPlane = tuple


class _Axis:
    """Sorted 1-D nodes and the bracketing cell of a coordinate (uniform fast path)."""

    def __init__(self, nodes: NDArray[np.float64]):
        self.nodes = np.asarray(nodes, dtype=np.float64)
        n = self.nodes.size
        if n < 2 or not np.all(np.diff(self.nodes) > 0):
            raise ValueError("nodes must be at least 2 and strictly increasing")
        step = (self.nodes[-1] - self.nodes[0]) / (n - 1)
        expect = self.nodes[0] + step * np.arange(n)
        self.uniform = bool(np.max(np.abs(self.nodes - expect)) <= 1e-10 * max(abs(step), 1e-300) * n)
        self.step = step

    def locate(self, x: NDArray[np.float64]) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
        """Cell index i (nodes[i] <= x <= nodes[i+1]) and fraction in [0, 1]; x is clipped."""
        nodes = self.nodes
        x = np.clip(x, nodes[0], nodes[-1])
        if self.uniform:
            i = np.floor((x - nodes[0]) / self.step).astype(np.intp)
        else:
            i = np.searchsorted(nodes, x, side="right") - 1
        i = np.clip(i, 0, nodes.size - 2)
        frac = (x - nodes[i]) / (nodes[i + 1] - nodes[i])
        return i, np.clip(frac, 0.0, 1.0)


def _bilinear(table: NDArray[np.float64], i: NDArray[np.intp], s: NDArray[np.float64],
              k: NDArray[np.intp], t: NDArray[np.float64]) -> NDArray[np.float64]:
    """Bilinear value in cell (i, k) of table[first axis, second axis], fractions (s, t)."""
    return ((1.0 - s) * (1.0 - t) * table[i, k] + s * (1.0 - t) * table[i + 1, k]
            + (1.0 - s) * t * table[i, k + 1] + s * t * table[i + 1, k + 1])


def _check_power(J: NDArray[np.float64], what: str) -> None:
    if not np.all(np.isfinite(J)):
        raise ValueError(f"{what}: power has NaN or inf values")
    if np.any(J < 0):
        raise ValueError(f"{what}: power has negative values (min {np.min(J):.6g})")


def _pole_mean(row: NDArray[np.float64], name: str) -> float:
    mean = float(np.mean(row))
    spread = float(np.max(row) - np.min(row))
    if spread > _REL_TOL * max(abs(mean), np.max(np.abs(row)), 1e-300):
        logger.warning("%s: J at theta = 0 differs between azimuths (min %.6g, max %.6g); using the mean %.6g",
                       name, float(np.min(row)), float(np.max(row)), mean)
    return mean


def _stokes_pole_mean(rows: NDArray[np.float64], scale: float, name: str, what: str) -> NDArray[np.float64]:
    """Mean over the azimuths of Stokes pole rows (k, n_az); logged when they differ (relative to I = ``scale``)."""
    mean = np.array([float(np.mean(r)) for r in rows])
    spread = np.max(rows, axis=1) - np.min(rows, axis=1)
    if np.any(spread > _REL_TOL * max(scale, 1e-300)):
        logger.warning("%s: %s differ between azimuths by up to %.3g of I; using their means",
                       name, what, float(np.max(spread)) / max(scale, 1e-300))
    return mean


class _PolarTable:
    """J on nodes theta_k (rad, >= 0) x azimuths phi_m (rad, [0, 2 pi)), periodic in phi.

    Built from half-planes (azimuth, theta nodes, J profile[, Stokes profile]): the theta
    nodes common to all half-planes are kept (up to the smallest extent), azimuths equal
    to within 1e-9 rad are merged (their mean), the theta = 0 (and 180 deg) row is
    replaced by its mean, and the azimuth gap that closes the circle must not exceed the
    largest gap between the given azimuths (otherwise part of the circle has no data).
    When every half-plane carries a (3, n) Ludwig-3 Stokes profile (Q3, U3, V), the same
    operations give :attr:`stokes` (3, n_theta, n_az); J itself is computed exactly as
    without them.  At theta = 180 deg only V is averaged: the Ludwig-3 basis is singular
    there (it turns by 2 phi with the azimuth), so Q3, U3 keep their value per azimuth.

    Data on one plane only, i.e. one azimuth, or two azimuths 180 deg apart (a single
    polar cut, or a theta-phi grid with the columns phi and phi + 180 deg), cannot tell
    how the pattern varies with azimuth: the table is then taken as azimuthally
    symmetric, each theta node the mean of the plane's two sides (J, Q3, U3, V alike),
    constant in azimuth, with a logged warning naming the file.  (Linear interpolation
    in azimuth between the two sides would give the same integral of J, but a pattern
    whose azimuthal shape is an artefact of the interpolation.)
    """

    def __init__(self, half_planes: Sequence[_HalfPlane], name: str):
        if not half_planes:
            raise ValueError(f"{name}: no data")
        with_stokes = all(len(hp) > 3 and hp[3] is not None for hp in half_planes)
        lo = max(float(hp[1][0]) for hp in half_planes)
        hi = min(float(hp[1][-1]) for hp in half_planes)
        if hi < lo + _ANGLE_TOL:
            raise ValueError(f"{name}: the half-planes share no theta range (common [{np.degrees(lo):.6g}, "
                             f"{np.degrees(hi):.6g}] deg)")
        ref_nodes: Optional[NDArray[np.float64]] = None
        rows, srows, azimuths = [], [], []
        for hp in half_planes:
            az, nodes, prof = hp[0], hp[1], hp[2]
            keep = (nodes >= lo - _ANGLE_TOL) & (nodes <= hi + _ANGLE_TOL)
            nd = nodes[keep]
            if ref_nodes is None:
                ref_nodes = nd
            elif nd.size != ref_nodes.size or np.max(np.abs(nd - ref_nodes)) > _ANGLE_TOL:
                raise ValueError(f"{name}: the cuts/columns are not sampled on common theta nodes "
                                 f"(azimuth {np.degrees(az):.6g} deg differs)")
            rows.append(prof[keep])
            if with_stokes:
                srows.append(np.asarray(hp[3], dtype=np.float64)[:, keep])
            azimuths.append(float(np.mod(az, _TWO_PI)))
        theta = np.array(ref_nodes, dtype=np.float64)
        if theta.size < 2:
            raise ValueError(f"{name}: fewer than 2 theta nodes in the common range")
        if abs(theta[0]) <= _ANGLE_TOL:
            theta[0] = 0.0
        az = np.array(azimuths)
        az[az > _TWO_PI - _ANGLE_TOL] = 0.0
        prof = np.array(rows)  # (n_az, n_theta)
        order = np.argsort(az, kind="stable")
        az, prof = az[order], prof[order]
        sprof = np.array(srows)[order] if with_stokes else None  # (n_az, 3, n_theta)
        m_az, table, stokes = self._merge(az, prof, sprof, theta, name)
        self.theta = theta
        self.phi = m_az
        self.table = table
        self.stokes = stokes
        # periodic extension: node phi_0 + 2 pi closes the circle
        self._theta_axis = _Axis(theta)
        self._phi_axis = _Axis(np.append(m_az, m_az[0] + _TWO_PI))
        self._ext = np.concatenate([table, table[:, :1]], axis=1)
        self._ext_stokes = (None if stokes is None else
                            [np.concatenate([s, s[:, :1]], axis=1) for s in stokes])

    @staticmethod
    def _merge(az, prof, sprof, theta, name):
        """Merge equal azimuths, average the pole rows, check the circle; (azimuths, J table, Stokes tables)."""
        groups = np.concatenate([[0], np.cumsum(np.diff(az) > _ANGLE_TOL)])
        n_az = int(groups[-1]) + 1
        m_az = np.array([az[groups == g][0] for g in range(n_az)])
        m_prof = np.empty((n_az, theta.size))
        m_sprof = None if sprof is None else np.empty((n_az, 3, theta.size))
        for g in range(n_az):
            sel = prof[groups == g]
            if sel.shape[0] > 1:
                spread = np.max(sel, axis=0) - np.min(sel, axis=0)
                if np.any(spread > _REL_TOL * np.maximum(np.max(np.abs(sel), axis=0), 1e-300)):
                    logger.warning("%s: %d half-planes at azimuth %.6g deg disagree; using their mean",
                                   name, sel.shape[0], np.degrees(m_az[g]))
            m_prof[g] = np.mean(sel, axis=0)
            if m_sprof is not None:
                m_sprof[g] = np.mean(sprof[groups == g], axis=0)
        plane = ""
        if n_az == 2 and abs(m_az[1] - m_az[0] - np.pi) <= _ANGLE_TOL:  # one plane: a single polar cut
            differ = float(np.max(np.abs(m_prof[1] - m_prof[0]))) / max(float(np.max(m_prof)), 1e-300)
            plane = (f"; its two sides phi = {np.degrees(m_az[0]):.6g} and {np.degrees(m_az[1]):.6g} deg "
                     f"(differing by up to {differ:.3g} of the peak J) are averaged")
            m_az, m_prof = m_az[:1], np.mean(m_prof, axis=0, keepdims=True)
            m_sprof = None if m_sprof is None else np.mean(m_sprof, axis=0, keepdims=True)
            n_az = 1
        table = m_prof.T.copy()  # (n_theta, n_az)
        stokes = None if m_sprof is None else np.ascontiguousarray(np.transpose(m_sprof, (1, 2, 0)))
        if theta[0] == 0.0:
            table[0, :] = _pole_mean(table[0, :], name)
            if stokes is not None:
                stokes[:, 0, :] = _stokes_pole_mean(stokes[:, 0, :], float(table[0, 0]), name,
                                                    "the Ludwig-3 Q3, U3, V at theta = 0")[:, None]
        if abs(theta[-1] - np.pi) <= _ANGLE_TOL:  # theta = 180 deg is one direction too
            theta[-1] = np.pi
            table[-1, :] = _pole_mean(table[-1, :], name)
            if stokes is not None:
                stokes[2, -1, :] = _stokes_pole_mean(stokes[2:, -1, :], float(table[-1, 0]), name,
                                                     "V at theta = 180 deg")[0]
        if n_az == 1:
            logger.warning("%s: data on one plane only (a single polar cut or azimuth): treated as azimuthally "
                           "symmetric, J(theta) the same at every azimuth%s", name, plane)
        else:
            gaps = np.diff(m_az)
            closing = m_az[0] + _TWO_PI - m_az[-1]
            if closing > np.max(gaps) * (1 + 1e-6) + _ANGLE_TOL:
                raise ValueError(f"{name}: the azimuths [{np.degrees(m_az[0]):.6g}, {np.degrees(m_az[-1]):.6g}] "
                                 f"deg do not cover the full circle (gap of {np.degrees(closing):.6g} deg, "
                                 f"largest step {np.degrees(np.max(gaps)):.6g} deg)")
        _check_power(table, name)
        if stokes is not None and not np.all(np.isfinite(stokes)):
            raise ValueError(f"{name}: Stokes parameters have NaN or inf values")
        return m_az, table, stokes

    def locate(self, theta: NDArray[np.float64], phi: NDArray[np.float64]):
        """Cell and fractions (i, s, k, t) of (theta, phi) in the periodic table."""
        i, s = self._theta_axis.locate(theta)
        p = np.mod(phi, _TWO_PI)
        p = np.where(p < self.phi[0], p + _TWO_PI, p)
        k, t = self._phi_axis.locate(p)
        return i, s, k, t

    def __call__(self, theta: NDArray[np.float64], phi: NDArray[np.float64]) -> NDArray[np.float64]:
        i, s, k, t = self.locate(theta, phi)
        return _bilinear(self._ext, i, s, k, t)

    def stokes_at(self, theta: NDArray[np.float64], phi: NDArray[np.float64]) -> NDArray[np.float64]:
        """(I, Q3, U3, V) bilinear on the nodes, shape (4, ...); I is exactly :meth:`__call__`."""
        i, s, k, t = self.locate(theta, phi)
        out = [_bilinear(self._ext, i, s, k, t)]
        if self._ext_stokes is None:
            out += [np.zeros_like(out[0])] * 3
        else:
            out += [_bilinear(e, i, s, k, t) for e in self._ext_stokes]
        return np.stack(out)


def _two_sided_half_planes(theta_prime_deg: NDArray[np.float64], phi_prime_deg: float, prof: NDArray[np.float64],
                           stokes: Optional[NDArray[np.float64]] = None) -> list[_HalfPlane]:
    """Half-planes of one polar cut (theta' in degrees, any sign, any order).

    ``stokes`` (3, n): the Ludwig-3 Q3, U3, V at the cut's points, which need no sign change
    when the theta' < 0 side becomes the half-plane phi' + 180 deg (docs/conventions.md #30-#38).
    """
    order = np.argsort(theta_prime_deg)
    tp = np.radians(np.asarray(theta_prime_deg, dtype=np.float64)[order])
    pr = np.asarray(prof, dtype=np.float64)[order]
    st = None if stokes is None else np.asarray(stokes, dtype=np.float64)[:, order]
    out = []
    pos = tp >= -_ANGLE_TOL
    if np.count_nonzero(pos) >= 1:
        out.append((np.radians(phi_prime_deg), np.abs(tp[pos]), pr[pos], None if st is None else st[:, pos]))
    neg = tp <= _ANGLE_TOL
    if np.count_nonzero(neg) >= 1 and np.min(tp) < -_ANGLE_TOL:
        out.append((np.radians(phi_prime_deg) + np.pi, np.abs(tp[neg])[::-1], pr[neg][::-1],
                    None if st is None else st[:, neg][:, ::-1]))
    return out
