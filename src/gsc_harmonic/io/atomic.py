"""Atomic writes: a file appears at its final path complete or not at all; JSON and text through them.

Every writer of the package goes through :func:`atomic_path`: the file is
written under a hidden temporary name in the destination directory and renamed
onto its final name (``os.replace``, atomic on POSIX) only once it is complete.
A run that fails or is interrupted never leaves a truncated product at a final
path; a process killed with SIGKILL may leave a ``.<name>.tmp-<pid>`` file
behind, never a partial ``<name>``.

This module imports nothing from the physics layers.
"""
from __future__ import annotations

import contextlib
import dataclasses
import json
import logging
import math
import os
from pathlib import Path
from typing import Any, Iterator, Mapping, Union

import numpy as np

logger = logging.getLogger(__name__)

__all__ = ["PathLike", "atomic_path", "os_error_naming", "write_text", "write_json", "read_json", "to_jsonable"]

PathLike = Union[str, "os.PathLike[str]"]


def _temp_name(final: Path, suffix: str = "") -> Path:
    return final.with_name(f".{final.name}.tmp-{os.getpid()}{suffix}")


def _fsync_file(path: Path) -> None:
    """Flush a finished file to disk before it is renamed (best effort)."""
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:  # pragma: no cover - e.g. permissions
        return
    try:
        os.fsync(fd)
    except OSError:  # pragma: no cover - file systems without fsync
        pass
    finally:
        os.close(fd)


@contextlib.contextmanager
def atomic_path(final_path: PathLike, *, suffix: str = "") -> Iterator[Path]:
    """Yield a temporary path that replaces ``final_path`` on success.

    Parameters
    ----------
    final_path : path-like
        Where the file must end up.  Its directory must exist.
    suffix : str, optional
        Appended to the temporary name, for writers that infer the format
        from the extension (e.g. ``".fits.gz"``).

    Yields
    ------
    pathlib.Path
        ``<dir>/.<name>.tmp-<pid><suffix>``, in the same directory as the
        final path (so the rename stays on one file system).  The caller
        writes the complete file there.

    Notes
    -----
    On normal exit the temporary file is fsync'ed and ``os.replace``'d onto
    ``final_path``; an existing file there is replaced atomically.  On any
    exception, ``KeyboardInterrupt`` included, the temporary file is removed,
    ``final_path`` is left as it was, and the exception propagates; an ``OSError``
    (disk full, a file-size limit, permissions) is raised again as an ``OSError``
    of the same errno whose message names ``final_path``.

    Raises
    ------
    FileNotFoundError
        If the body exits normally without having created the temporary file.
    """
    final = Path(final_path)
    tmp = _temp_name(final, suffix)
    try:
        if tmp.exists():  # left over by a killed process that had our pid
            tmp.unlink()
        try:
            yield tmp
            written = tmp.exists()
            if written:
                _fsync_file(tmp)
                os.replace(tmp, final)
        except BaseException:
            with contextlib.suppress(FileNotFoundError):
                tmp.unlink()
            raise
    except OSError as exc:
        raise os_error_naming(exc, final, tmp) from exc
    if not written:
        raise FileNotFoundError(f"nothing was written to {tmp} for {final}")
    logger.debug("wrote %s", final)


def os_error_naming(exc: OSError, path: PathLike, temporary: PathLike | None = None) -> OSError:
    """``exc`` again, with a message that names ``path`` (a disk-full error from a library names no file).

    ``exc`` itself when its message already names ``path``; otherwise an ``OSError`` of
    the same errno (hence the same subclass), ``"cannot write <path>: <reason>"``, keeping
    the name of any other file than ``temporary`` that ``exc`` names.
    """
    final = Path(path)
    if str(final) in str(exc):
        return exc
    detail = exc.strerror if (exc.strerror and exc.errno is not None) else (str(exc) or type(exc).__name__)
    if exc.filename and (temporary is None or Path(exc.filename) != Path(temporary)):
        detail += f": {exc.filename}"
    if exc.errno is None:
        return OSError(f"cannot write {final}: {detail}")
    return OSError(exc.errno, f"cannot write {final}: {detail}")  # OSError(errno, ...) picks the subclass


def write_text(path: PathLike, text: str) -> Path:
    """Write UTF-8 text atomically (e.g. ``config.toml``); returns the path."""
    path = Path(path)
    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")
    return path


def to_jsonable(obj: Any) -> Any:
    """Plain JSON types: numpy scalars/arrays converted, non-finite floats -> None."""
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, (list, tuple, set, frozenset)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.generic):
        return to_jsonable(obj.item())
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, (str, int, bool)) or obj is None:
        return obj
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    if hasattr(obj, "__dataclass_fields__"):
        return to_jsonable(dataclasses.asdict(obj))
    raise TypeError(f"cannot write {type(obj).__name__} {obj!r} as JSON")


def write_json(path: PathLike, obj: Any, *, indent: int = 2) -> Path:
    """Write ``obj`` as strict JSON, atomically.

    numpy scalars and arrays become numbers and lists, paths strings,
    dataclasses dicts; NaN and infinities become ``null`` (strict JSON has
    no representation for them).
    """
    text = json.dumps(to_jsonable(obj), indent=indent, allow_nan=False) + "\n"
    return write_text(path, text)


def read_json(path: PathLike) -> Any:
    """Read a JSON file."""
    with open(path, encoding="utf-8") as f:
        return json.load(f)
