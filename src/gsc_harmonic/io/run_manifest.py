"""The manifest ``run.json`` of a run directory: which run it holds, and whether that run is complete.

Every run directory (paper run, mission, comparison) holds ``run.json``
(docs/file_formats.md, "Run directory").  It is written first, atomically,
with ``"status": "incomplete"`` before any product file, and rewritten last
with ``"status": "complete"``, the finish time and the list of product files.
A directory whose ``run.json`` is missing or says ``"incomplete"`` is not a
complete run, whatever else it holds.

The ``identity`` of a run is everything that determines its contents: the
resolved configuration without the output keys that do not (``output.directory``,
``output.overwrite``, ``output.figures``) and the sha256 of every input file
(:func:`run_identity`).  ``--resume`` continues a mission only into a directory
of the same identity; :func:`identity_differences` names what differs.
"""
from __future__ import annotations

import datetime
import errno
import hashlib
import json
import os
import re
import stat
from collections.abc import Iterable, Mapping
from pathlib import Path
from typing import Any

from .._version import __version__
from ..config import RunConfig, config_to_dict
from .atomic import PathLike, read_json, to_jsonable, write_json

__all__ = [
    "FORMAT",
    "MANIFEST",
    "PRODUCT_NAMES",
    "RUN_KINDS",
    "begin_run",
    "describe_differences",
    "file_sha256",
    "finish_run",
    "identity_differences",
    "is_temporary",
    "read_manifest",
    "run_identity",
]

#: the manifest's file name in a run directory
MANIFEST = "run.json"
#: the manifest's ``format``: identifies the file and its layout version
FORMAT = "gsc_harmonic.run/1"
RUN_KINDS = ("paper", "mission", "compare")
#: names a run of this package writes at the top of its directory (``figures`` is a directory)
PRODUCT_NAMES = frozenset({"config.toml", "tod.h5", "maps.fits", "summary.json", "figures", "mission.h5",
                           "mission.partial.h5", "comparison.md", "comparison.json", MANIFEST})
#: output keys that do not change a run's contents (a mission writes no figures)
NOT_IDENTITY = ("directory", "overwrite", "figures")

_TEMPORARY = re.compile(r"^\..+\.tmp-\d+")  # gsc_harmonic.io.atomic's temporary names
_HASHES: dict[tuple[str, int, int], str] = {}


def is_temporary(name: str) -> bool:
    """True for a temporary file name of :func:`gsc_harmonic.io.atomic.atomic_path` (``.<name>.tmp-<pid>...``)."""
    return bool(_TEMPORARY.match(name))


def file_sha256(path: PathLike) -> str:
    """``"sha256:<hex>"`` of a regular file's bytes (remembered while its size and modification time stay the same).

    Raises
    ------
    OSError
        The file is missing, unreadable or not a regular file (a FIFO, device or directory).
    """
    p = Path(path).resolve()
    st = p.stat()
    if not stat.S_ISREG(st.st_mode):  # a FIFO or device would block or never end
        raise OSError(errno.EINVAL, f"{p} is not a regular file")
    key = (str(p), st.st_size, st.st_mtime_ns)
    if key not in _HASHES:
        h = hashlib.sha256()
        with open(p, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
        _HASHES[key] = "sha256:" + h.hexdigest()
    return _HASHES[key]


def run_identity(cfg: RunConfig, **extra: Any) -> dict[str, Any]:
    """What determines a run's contents: the configuration (output keys of ``NOT_IDENTITY`` aside) and its inputs.

    ``inputs`` maps each configuration key naming a file (``sky.source`` for a FITS sky,
    ``beam.<region>`` for a GRASP file) to the file's sha256; a built-in sky is fully
    given by its ``[sky]`` keys (source, nside, seed, fwhm_arcmin, cmb_r ...), which are
    part of the configuration.  ``extra`` adds top-level entries (a mission's resolved
    thread count).  The result is plain JSON (as read back).

    Raises
    ------
    OSError
        An input file cannot be read (the message names the key and the file).
    """
    d = config_to_dict(cfg)
    for key in NOT_IDENTITY:
        d["output"].pop(key, None)
    files = {"sky.source": cfg.sky.source} if cfg.sky.is_file else {}
    files.update({f"beam.{name}": path for name, path in cfg.beam.region_files.items()})
    inputs = {}
    for key, path in files.items():
        try:
            inputs[key] = file_sha256(path)
        except OSError as exc:
            raise OSError(exc.errno, f"cannot read {key} = {path}: {exc.strerror or exc}") from exc
    d["inputs"] = inputs
    d.update(extra)
    return json.loads(json.dumps(to_jsonable(d), allow_nan=False))


def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, Mapping) and v:
            out.update(_flatten(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


_ABSENT = "(absent)"


def identity_differences(old: Any, new: Any) -> list[tuple[str, Any, Any]]:
    """``(dotted key, old value, new value)`` of every entry where two identities differ (``"(absent)"`` if missing)."""
    a = _flatten(old) if isinstance(old, Mapping) else {"identity": old}
    b = _flatten(new) if isinstance(new, Mapping) else {"identity": new}
    keys = list(b) + [k for k in a if k not in b]
    return [(k, a.get(k, _ABSENT), b.get(k, _ABSENT)) for k in keys if a.get(k, _ABSENT) != b.get(k, _ABSENT)]


def _short(v: Any) -> str:
    text = json.dumps(v) if not (isinstance(v, str) and v == _ABSENT) else v
    if isinstance(v, str) and v.startswith("sha256:"):
        return v[:19] + "..."
    return text if len(text) <= 60 else text[:57] + "..."


def describe_differences(diffs: list[tuple[str, Any, Any]], limit: int = 4) -> str:
    """``"key: old -> new, ..."`` for the first ``limit`` differences, then ``"and N more"``."""
    parts = [f"{k}: {_short(a)} -> {_short(b)}" for k, a, b in diffs[:limit]]
    if len(diffs) > limit:
        parts.append(f"and {len(diffs) - limit} more")
    return ", ".join(parts)


def read_manifest(directory: PathLike) -> dict[str, Any] | None:
    """The manifest of ``directory``, or None if it has none.

    Raises
    ------
    ValueError
        ``run.json`` is not a manifest of this format (the message names the file).
    """
    path = Path(directory) / MANIFEST
    if not path.is_file():
        return None
    try:
        m = read_json(path)
    except (OSError, ValueError) as exc:
        raise ValueError(f"{path}: not a readable run manifest ({exc})") from exc
    if not isinstance(m, dict) or m.get("format") != FORMAT:
        found = m.get("format") if isinstance(m, dict) else type(m).__name__
        raise ValueError(f"{path}: not a {FORMAT} run manifest (format = {found!r})")
    return m


def _now() -> str:
    return datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")


def begin_run(directory: PathLike, kind: str, identity: Mapping[str, Any], *, resume: bool = False
              ) -> dict[str, Any]:
    """Mark ``directory`` as holding an incomplete run of ``kind`` and ``identity`` (write ``run.json``).

    The ``started`` time of a manifest already there for the same kind and identity is
    kept when that run is incomplete, or when ``resume`` continues it (``resumed`` is then
    the time now).  Returns the manifest written.
    """
    if kind not in RUN_KINDS:
        raise ValueError(f"run kind must be one of {RUN_KINDS}, got {kind!r}")
    d = Path(directory)
    now = _now()
    try:
        old = read_manifest(d)
    except ValueError:
        old = None
    same = old is not None and old.get("kind") == kind and old.get("identity") == identity
    m: dict[str, Any] = {"format": FORMAT, "status": "incomplete", "kind": kind, "identity": dict(identity),
                         "package_version": __version__,
                         "started": old.get("started", now) if same and (resume or old.get("status") != "complete")
                         else now}
    if same and resume:
        m["resumed"] = now
    write_json(d / MANIFEST, m)
    return m


def finish_run(directory: PathLike, manifest: Mapping[str, Any], files: Iterable[PathLike]) -> dict[str, Any]:
    """Rewrite ``run.json`` last: ``"status": "complete"``, ``finished`` and ``files`` (relative path, bytes).

    ``files`` are the run's product files, as paths inside ``directory`` (e.g. what the
    writers returned).  Returns the manifest written.
    """
    d = Path(directory)
    root = os.path.abspath(d)
    listed = []
    for f in files:
        rel = Path(os.path.relpath(os.path.abspath(f), root))
        if rel.parts[:1] == ("..",) or rel.is_absolute():
            raise ValueError(f"finish_run: {f} is not inside {d}")
        listed.append({"path": rel.as_posix(), "bytes": os.path.getsize(f)})
    m = dict(manifest)
    m.update(status="complete", finished=_now(), files=sorted(listed, key=lambda e: e["path"]))
    write_json(d / MANIFEST, m)
    return m
