"""Files: atomic writes, folder swaps, checksums and strict JSON, in one place.

Every result file the package writes (netCDF, Parquet, CSV, JSON, figures) goes through
`atomic_write()` or `atomic_write_bytes()`: the data is written to a temporary file in
the destination's folder, flushed and fsynced, then renamed over the destination with
`os.replace()`. A reader, or a rerun after an interruption, sees the old file or the whole
new one, never a half-written one. The temporary file is removed if the write fails or is
interrupted by an exception (``KeyboardInterrupt`` included).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import shutil
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import numpy as np

__all__ = [
    "atomic_write",
    "atomic_write_bytes",
    "atomic_write_text",
    "dump_json",
    "fsync_dir",
    "sha256_bytes",
    "sha256_text",
    "swap_into_place",
    "to_jsonable",
]


def fsync_dir(path: Path) -> None:
    """Flush a folder's entries (the renames in it) to disk, where the OS allows it."""
    with contextlib.suppress(OSError):
        fd = os.open(path, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


def temporary_sibling(path: Path) -> Path:
    """A fresh, hidden name next to ``path`` (same folder, so the rename is atomic)."""
    return path.with_name(f".tmp-{path.name}-{os.getpid()}-{time.monotonic_ns()}")


@contextlib.contextmanager
def atomic_write(path: str | os.PathLike[str]) -> Iterator[Path]:
    """Yield a temporary path next to ``path``; on success rename it over ``path``.

    Examples
    --------
    >>> import tempfile, pathlib
    >>> out = pathlib.Path(tempfile.mkdtemp()) / "a.txt"
    >>> with atomic_write(out) as tmp:
    ...     _ = tmp.write_text("done")
    >>> out.read_text()
    'done'
    """
    path = Path(path)
    tmp = temporary_sibling(path)
    try:
        yield tmp
        if tmp.exists():
            with open(tmp, "rb+") as fh:
                os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink()
        raise
    fsync_dir(path.parent)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> None:
    """Write ``data`` to ``path`` atomically (see the module docstring)."""
    with atomic_write(path) as tmp, open(tmp, "wb") as fh:
        fh.write(data)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> None:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    atomic_write_bytes(path, text.encode("utf-8"))


def write_with(path: str | os.PathLike[str], writer: Callable[[Path], Any]) -> None:
    """Call ``writer(tmp)`` on a temporary path and rename the result over ``path``.

    Raises
    ------
    OSError
        Of the writer's kind, naming ``path`` (not the temporary file) and the OS reason.
    """
    try:
        with atomic_write(path) as tmp:
            writer(tmp)
    except OSError as exc:  # h5py names the temporary file in a long message of its own
        reason = os.strerror(exc.errno) if exc.errno else str(exc)
        raise type(exc)(exc.errno, f"cannot write the output file ({reason})", str(path)) from exc


def swap_into_place(stage: Path, out: Path) -> None:
    """Replace folder ``out`` by the finished folder ``stage`` (same parent) in two renames."""
    if out.exists():
        old = out.with_name(f".{out.name}.old-{os.getpid()}")
        os.replace(out, old)
        os.replace(stage, out)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(stage, out)
    fsync_dir(out.parent)


def sha256_bytes(data: bytes) -> str:
    """Hex SHA-256 of ``data``."""
    return hashlib.sha256(data).hexdigest()


def sha256_text(text: str) -> str:
    """Hex SHA-256 of the UTF-8 encoding of ``text``."""
    return sha256_bytes(text.encode())


def to_jsonable(obj: Any) -> Any:
    """``obj`` as strict JSON data: numpy scalars and arrays to Python, tuples to lists,
    mapping keys to strings, and non-finite floats to ``None`` (JSON has no NaN or inf).

    Examples
    --------
    >>> to_jsonable({"a": np.float64("nan"), 1: (np.int64(2), np.array([0.5]))})
    {'a': None, '1': [2, [0.5]]}
    """
    if isinstance(obj, dict):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


def dump_json(obj: Any, *, indent: int | None = 2, sort_keys: bool = False) -> str:
    """Strict JSON text of ``obj`` (through `to_jsonable()`; never ``NaN``)."""
    return json.dumps(to_jsonable(obj), indent=indent, sort_keys=sort_keys, allow_nan=False)
