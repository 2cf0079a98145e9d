"""The output directory of a run: created, never silently clobbered, always marked complete or incomplete.

:func:`prepare_run_dir` applies the rules of docs/file_formats.md, "Run directory":
a fresh run takes a missing or empty directory; ``overwrite`` takes one that holds
only a previous run's files, marks it incomplete and removes them; ``resume``
continues a mission only in a directory whose manifest (``run.json``,
:mod:`.run_manifest`) is a mission's of the same identity.
"""
from __future__ import annotations

import logging
import shutil
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from .atomic import PathLike
from .run_manifest import (
    MANIFEST,
    PRODUCT_NAMES,
    begin_run,
    describe_differences,
    identity_differences,
    is_temporary,
    read_manifest,
)

log = logging.getLogger(__name__)

__all__ = [
    "OutputDirInUseError",
    "abandon_run_dir",
    "ResumeRefusedError",
    "check_resumable_dir",
    "foreign_entries",
    "prepare_output_dir",
    "prepare_run_dir",
    "run_status",
]

#: at most this many foreign files are named in a refusal
_NAMED = 4


class OutputDirInUseError(FileExistsError):
    """The output directory exists and is not empty (a fresh run needs ``overwrite``, a mission may ``resume``)."""


class ResumeRefusedError(ValueError):
    """``resume`` was asked in a directory that does not hold a mission of the same identity."""


def prepare_output_dir(path: PathLike, overwrite: bool = False) -> Path:
    """Create an output directory, refusing a non-empty one unless ``overwrite`` (nothing is deleted).

    The plain check for writers without a run manifest; a run uses :func:`prepare_run_dir`.

    Raises
    ------
    FileExistsError
        ``path`` exists and is not empty (and ``overwrite`` is false), or is not a
        directory.  The message names the path.
    """
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise FileExistsError(f"output path {path} exists and is not a directory")
    if path.is_dir() and any(path.iterdir()) and not overwrite:
        raise OutputDirInUseError(
            f"output directory {path} exists and is not empty; choose another one or "
            "allow overwriting (output.overwrite = true)"
        )
    path.mkdir(parents=True, exist_ok=True)
    return path


def foreign_entries(path: PathLike, manifest: Mapping[str, Any] | None) -> list[str]:
    """Entries of ``path`` that are not a previous run's (relative names, sorted).

    A run's entries are the names of ``PRODUCT_NAMES`` (``figures`` a directory of
    PNG files, the others files), those listed in its manifest, and this package's
    temporary files; a symbolic link is always foreign.
    """
    root = Path(path)
    listed = {str(e.get("path", "")) for e in (manifest or {}).get("files", []) if isinstance(e, Mapping)}
    tops = {p.split("/", 1)[0] for p in listed}
    out = []
    for e in sorted(root.iterdir()):
        name = e.name
        if e.is_symlink():
            out.append(name)
        elif e.is_dir():
            if name not in ("figures", *(t for t in tops if t not in PRODUCT_NAMES)):
                out.append(name + "/")
                continue
            for q in sorted(e.rglob("*")):
                rel = q.relative_to(root).as_posix()
                ok = q.is_file() and not q.is_symlink() and (q.suffix == ".png" or rel in listed
                                                              or is_temporary(q.name))
                if not ok:
                    out.append(rel + ("/" if q.is_dir() else ""))
        elif name not in PRODUCT_NAMES and name not in listed and not is_temporary(name):
            out.append(name)
    return out


def run_status(path: PathLike) -> str | None:
    """The ``status`` of ``path``'s manifest (``"incomplete"`` or ``"complete"``); None without a readable one."""
    try:
        m = read_manifest(path)
    except (OSError, ValueError):
        return None
    return None if m is None else str(m.get("status"))


def abandon_run_dir(path: PathLike, *, existed: bool) -> bool:
    """Undo :func:`prepare_run_dir` for a run that failed before writing any product.

    When ``path`` holds nothing but an incomplete ``run.json``, that manifest is
    removed, and so is the directory itself if it did not exist before the run
    (``existed``).  Anything else (a product, a partial mission file) is left as
    it is: the directory then stays visibly incomplete.

    Returns
    -------
    bool
        True when the manifest was removed.
    """
    p = Path(path)
    if not p.is_dir() or [e.name for e in p.iterdir()] != [MANIFEST] or run_status(p) != "incomplete":
        return False
    (p / MANIFEST).unlink()
    if not existed:
        p.rmdir()
    log.debug("removed the manifest of %s: the run wrote nothing", p)
    return True


def _named(entries: list[str]) -> str:
    more = f" and {len(entries) - _NAMED} more" if len(entries) > _NAMED else ""
    return ", ".join(entries[:_NAMED]) + more


def _remove_products(path: Path, keep: str = MANIFEST) -> None:
    """Remove every entry of ``path`` but ``keep`` (checked by :func:`foreign_entries` first)."""
    for e in sorted(path.iterdir()):
        if e.name == keep:
            continue
        if e.is_dir() and not e.is_symlink():
            shutil.rmtree(e)
        else:
            e.unlink()
        log.debug("removed %s", e)


def _manifest_or_refuse(path: Path, refuse: type[Exception]) -> dict[str, Any] | None:
    try:
        return read_manifest(path)
    except ValueError as exc:
        raise refuse(str(exc)) from exc


def prepare_run_dir(path: PathLike, *, kind: str, identity: Mapping[str, Any], overwrite: bool = False,
                    resume: bool = False) -> Path:
    """Make ``path`` the directory of a new (or, with ``resume``, continued) run and mark it incomplete.

    Parameters
    ----------
    path : path-like
        The output directory (created with its parents if missing).
    kind : str
        ``"paper"``, ``"mission"`` or ``"compare"`` (the manifest's ``kind``).
    identity : mapping
        What determines the run's contents (:func:`~.run_manifest.run_identity`).
    overwrite : bool
        Accept a directory that holds only a previous run's files (names of a run's
        products, those of its manifest and temporary files): ``run.json`` is rewritten
        first (incomplete), then the other entries are removed.
    resume : bool
        A mission only: continue the run in ``path`` (nothing removed but stray
        temporary files) when its manifest is a mission's of the same ``identity``;
        a missing or empty directory starts afresh.

    Returns
    -------
    pathlib.Path
        ``path``, holding ``run.json`` with ``"status": "incomplete"``.

    Raises
    ------
    NotADirectoryError
        ``path`` exists and is not a directory.
    OutputDirInUseError
        ``path`` is not empty and neither ``overwrite`` nor ``resume`` is given.
    FileExistsError
        ``overwrite`` in a directory with files that are not a run's (up to four named).
    ResumeRefusedError
        ``resume`` in a directory without a mission's manifest, or of another identity
        (the message names the differing keys, old -> new).
    """
    path = Path(path)
    if resume and kind != "mission":
        raise ValueError(f"resume applies to missions only, not to a {kind} run")
    if path.exists() and not path.is_dir():
        raise NotADirectoryError(f"output path {path} exists and is not a directory")
    if not path.is_dir() or not any(path.iterdir()):
        path.mkdir(parents=True, exist_ok=True)
        begin_run(path, kind, identity)
        return path
    if resume:
        check_resumable_dir(path, identity)
        for e in path.iterdir():  # left by a killed process
            if is_temporary(e.name) and e.is_file():
                e.unlink()
        begin_run(path, kind, identity, resume=True)
        return path
    if not overwrite:
        raise OutputDirInUseError(f"output directory {path} exists and is not empty; choose another one or "
                                  "allow overwriting (output.overwrite = true)")
    old = _manifest_or_refuse(path, FileExistsError)
    foreign = foreign_entries(path, old)
    if foreign:
        raise FileExistsError(f"output directory {path} holds files that are not a previous run's "
                              f"({_named(foreign)}); refusing to overwrite it: choose another output directory")
    begin_run(path, kind, identity)
    _remove_products(path)
    return path


def check_resumable_dir(path: Path, identity: Mapping[str, Any]) -> None:
    """Raise ResumeRefusedError unless ``path``'s manifest is a mission's of ``identity``."""
    m = _manifest_or_refuse(path, ResumeRefusedError)
    if m is None or m.get("kind") != "mission":
        what = f"it has no {MANIFEST}" if m is None else f"its {MANIFEST} is a {m.get('kind')} run's"
        raise ResumeRefusedError(f"{path} is not a mission run directory ({what}); cannot resume it")
    diffs = identity_differences(m.get("identity"), identity)
    if diffs:
        raise ResumeRefusedError(f"{path} holds a mission of a different configuration; cannot resume it "
                                 f"(differs in {describe_differences(diffs)})")
