"""The vocabularies of a HEALPix FITS sky's header: frame names, polarization conventions, temperature units.

Each maps what a file (or an argument) may say to the package's one spelling, and refuses
anything else by name: ``COORDSYS`` to healpy's ``"G"``, ``"E"``, ``"C"``; ``POLCCONV`` to
``"COSMO"`` or ``"IAU"`` (docs/conventions.md #22); ``TUNITn`` to a factor to K (Rayleigh-Jeans
antenna temperature; docs/file_formats.md, "FITS sky maps").  :mod:`gsc_harmonic.sky.fits` reads
the file.
"""
from __future__ import annotations

__all__ = ["normalise_coord", "unit_to_kelvin", "normalise_pol_convention", "POL_CONVENTIONS"]

_COORD_ALIASES: dict[str, str] = {
    "G": "G", "GALACTIC": "G",
    "E": "E", "ECLIPTIC": "E",
    "C": "C", "CELESTIAL": "C", "Q": "C", "EQUATORIAL": "C",
}

#: Polarization conventions a FITS sky may be written in (``POLCCONV``); the package's own is COSMO.
POL_CONVENTIONS: tuple[str, ...] = ("COSMO", "IAU")


# Multiplicative factor to kelvin (Rayleigh-Jeans antenna temperature).
_UNIT_TO_K: dict[str, float] = {
    "k": 1.0, "k_rj": 1.0, "krj": 1.0,
    "mk": 1.0e-3, "mk_rj": 1.0e-3, "mkrj": 1.0e-3,
    "uk": 1.0e-6, "uk_rj": 1.0e-6, "ukrj": 1.0e-6,
    "muk": 1.0e-6, "muk_rj": 1.0e-6, "mukrj": 1.0e-6,
    "\u00b5k": 1.0e-6, "\u00b5k_rj": 1.0e-6, "\u03bck": 1.0e-6, "\u03bck_rj": 1.0e-6,
}


def normalise_coord(value: str, *, what: str = "coordinate system") -> str:
    """Map a frame name to healpy's one-letter code ``"G"``, ``"E"`` or ``"C"``.

    Parameters
    ----------
    value : str
        ``G``/``GALACTIC``, ``E``/``ECLIPTIC`` or ``C``/``CELESTIAL``/``Q``/``EQUATORIAL``
        (case-insensitive, surrounding blanks ignored).
    what : str
        Description used in the error message.

    Raises
    ------
    ValueError
        If the name is not one of the above.
    """
    key = str(value).strip().upper()
    if key not in _COORD_ALIASES:
        raise ValueError(f"unknown {what} {value!r}; expected one of {sorted(_COORD_ALIASES)}")
    return _COORD_ALIASES[key]


def unit_to_kelvin(unit: str) -> float:
    """Factor converting values in ``unit`` to K (RJ antenna temperature).

    Parameters
    ----------
    unit : str
        ``K``, ``K_RJ``, ``mK``, ``uK``, ``muK`` (optionally ``_RJ``), case-insensitive.

    Raises
    ------
    ValueError
        For any other unit, naming it.
    """
    key = str(unit).strip().lower().replace(" ", "")
    if key not in _UNIT_TO_K:
        raise ValueError(
            f"unsupported temperature unit {unit!r}; accepted: K, K_RJ, mK, uK, muK "
            "(Rayleigh-Jeans antenna temperature)"
        )
    return _UNIT_TO_K[key]


def normalise_pol_convention(value: str, *, what: str = "polarization convention") -> str:
    """``"COSMO"`` or ``"IAU"`` from a POLCCONV value or an argument (case-insensitive, blanks ignored).

    Raises
    ------
    ValueError
        For any other value, naming it.
    """
    key = str(value).strip().upper()
    if key not in POL_CONVENTIONS:
        raise ValueError(f"unknown {what} {value!r}; expected one of {list(POL_CONVENTIONS)}")
    return key
