"""The one interface every antenna pattern implements.

A pattern is the antenna power response J(theta_bf, phi_bf) in the beam frame
(see :mod:`gsc_harmonic.conventions`): ``theta_bf`` in [0, pi] is the colatitude
from the beam centre z_bf and ``phi_bf`` in [0, 2 pi) the azimuth from x_bf toward
y_bf, both in radians.  J is linear power (not dB), in arbitrary units: every
engine divides by the integral of the *whole* pattern, so only ratios matter.

Both engines (harmonic and direct) evaluate J through :meth:`Pattern.power` only,
so a disagreement between them can only come from an engine.
"""
from __future__ import annotations

import abc

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["Pattern", "PatternDomainError"]


class PatternDomainError(ValueError):
    """A pattern was evaluated outside the angular range its data cover."""


class Pattern(abc.ABC):
    """Antenna power pattern J(theta_bf, phi_bf).

    Attributes
    ----------
    theta_min, theta_max : float
        Colatitude range (radians) over which the pattern is defined for every
        azimuth.  Evaluating outside raises :class:`PatternDomainError`.
    theta_breaks : numpy.ndarray
        Colatitudes (radians, sorted) where J or its theta-derivative may be
        discontinuous along every azimuth (e.g. the theta nodes of a bilinear
        grid).  Quadratures split their theta intervals there.  Empty for smooth
        patterns.
    name : str
        Human-readable description (file name or model), used in error messages.
    source : str or None
        Path of the file the pattern was read from (a GRASP file), None for a model;
        errors about the pattern's data name it.
    """

    theta_min: float = 0.0
    theta_max: float = np.pi
    theta_breaks: NDArray[np.float64] = np.zeros(0)
    name: str = "pattern"
    source: str | None = None

    @abc.abstractmethod
    def _power(self, theta: NDArray[np.float64], phi: NDArray[np.float64]) -> NDArray[np.float64]:
        """J at broadcast-compatible arrays already checked to be in range."""

    #: True when the pattern has polarized response (non-zero Q, U or V); intensity-only patterns keep False
    polarized: bool = False

    def _stokes(self, theta: NDArray[np.float64], phi: NDArray[np.float64]) -> NDArray[np.float64]:
        """(I, Q, U, V) at checked, broadcast arrays; the default is an unpolarized pattern (I = J)."""
        j = np.asarray(self._power(theta, phi), dtype=np.float64)
        zero = np.zeros_like(j)
        return np.stack([j, zero, zero, zero])

    def _checked(self, theta: ArrayLike, phi: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """theta, phi as broadcast float64 arrays, phi in [0, 2 pi), theta inside the pattern's coverage."""
        theta = np.asarray(theta, dtype=np.float64)
        phi = np.asarray(phi, dtype=np.float64)
        if phi.size and (float(np.min(phi)) < 0.0 or float(np.max(phi)) >= 2.0 * np.pi):
            phi = np.mod(phi, 2.0 * np.pi)  # only when needed: np.mod is a full extra pass
        if theta.size:
            tmin = float(np.min(theta))
            tmax = float(np.max(theta))
            tol = 1e-12
            if tmin < self.theta_min - tol or tmax > self.theta_max + tol or not np.isfinite(tmin + tmax):
                raise PatternDomainError(
                    f"{self.name}: theta_bf range [{np.degrees(tmin):.6g}, {np.degrees(tmax):.6g}] deg "
                    f"outside the pattern's coverage [{np.degrees(self.theta_min):.6g}, "
                    f"{np.degrees(self.theta_max):.6g}] deg"
                )
        theta, phi = np.broadcast_arrays(theta, phi)
        return theta, phi

    def power(self, theta: ArrayLike, phi: ArrayLike) -> NDArray[np.float64]:
        """Evaluate J(theta_bf, phi_bf), the total power (Stokes I).

        Parameters
        ----------
        theta, phi : array_like
            Beam-frame colatitude and azimuth in radians (broadcast together).
            ``phi`` is taken modulo 2 pi.

        Returns
        -------
        numpy.ndarray
            Linear power response, same (broadcast) shape, float64.
        """
        theta, phi = self._checked(theta, phi)
        return np.asarray(self._power(theta, phi), dtype=np.float64)

    def stokes(self, theta: ArrayLike, phi: ArrayLike) -> NDArray[np.float64]:
        """Evaluate the beam's Stokes parameters (I, Q, U, V) at (theta_bf, phi_bf).

        Q and U are referred to the local basis (e_theta, e_phi) of the beam
        frame at each point (docs/conventions.md #30-#31, #35); I equals
        :meth:`power`.  Units: the same linear power units as :meth:`power`.

        Parameters
        ----------
        theta, phi : array_like
            Beam-frame colatitude and azimuth in radians (broadcast together).

        Returns
        -------
        numpy.ndarray, shape (4, *broadcast shape)
            I, Q, U, V, float64.
        """
        theta, phi = self._checked(theta, phi)
        return np.asarray(self._stokes(theta, phi), dtype=np.float64)

    def __repr__(self) -> str:
        return f"<{type(self).__name__} {self.name}>"
