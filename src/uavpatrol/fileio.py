"""Writing outputs so that a failure never leaves something half-written looking complete.

Files are written under a temporary name beside their target and renamed into place;
an output folder is assembled as ``NAME.partial-<pid>`` and renamed to ``NAME`` only
when everything in it has been written.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
from pathlib import Path

from uavpatrol.errors import UserError


def read_json(path, what: str):
    """The JSON value in the file ``path``; UserError naming ``what`` (``route``, ``geofence``,
    ...) and the file when it is missing, unreadable or not JSON."""
    path = Path(path)
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise UserError(f"{what} file {path} does not exist; give the path of a JSON file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise UserError(f"cannot read {what} {path}: {exc}; fix or regenerate it") from exc


def ensure_writable_parent(path: Path) -> None:
    """Create ``path``'s parent folder; UserError if that is impossible."""
    parent = Path(path).resolve().parent
    try:
        parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise UserError(f"cannot create folder {parent}: {exc.strerror}; choose a writable output path") from exc
    if not os.access(parent, os.W_OK):
        raise UserError(f"folder {parent} is not writable; choose a writable output path")


def atomic_write_bytes(path, data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temporary file + rename)."""
    path = Path(path)
    ensure_writable_parent(path)
    tmp = path.with_name(f".{path.name}.tmp-{os.getpid()}")
    try:
        tmp.write_bytes(data)
        os.replace(tmp, path)
    finally:
        if tmp.exists():
            tmp.unlink()
    return path


def atomic_write_text(path, text: str) -> Path:
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path, obj) -> Path:
    return atomic_write_text(path, json.dumps(obj, indent=2, sort_keys=True) + "\n")


@contextlib.contextmanager
def atomic_output_dir(path, overwrite: bool = True):
    """Yield a temporary folder that becomes ``path`` only if the block succeeds.

    On an exception the temporary folder is removed and ``path`` is left as it was.
    An existing ``path`` is replaced when ``overwrite`` is true, else UserError.
    """
    path = Path(path)
    ensure_writable_parent(path)
    if path.exists() and not overwrite:
        raise UserError(f"{path} already exists; remove it or choose another output folder")
    if path.exists() and not path.is_dir():
        raise UserError(f"{path} exists and is not a folder; choose another output folder")
    tmp = path.with_name(f"{path.name}.partial-{os.getpid()}")
    if tmp.exists():
        shutil.rmtree(tmp)
    try:
        tmp.mkdir()
    except OSError as exc:
        raise UserError(f"cannot create {tmp}: {exc.strerror}; choose a writable output folder") from exc
    try:
        yield tmp
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    if path.exists():
        old = path.with_name(f"{path.name}.old-{os.getpid()}")
        os.replace(path, old)
        os.replace(tmp, path)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(tmp, path)
