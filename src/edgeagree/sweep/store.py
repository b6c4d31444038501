"""The output folder of a sweep: what is swept, the stored chunks and their checksums.

In the folder: ``sweep.json`` (what is swept), ``chunks/<key>.parquet`` (the metrics of one
chunk, written atomically with `_files.atomic_write_bytes`),
and ``manifest.jsonl``, one JSON line per stored chunk with its SHA-256, appended and
fsync'ed after the rename. A resumed sweep keeps every chunk whose file is present and
matches its checksum. At the end, [write_results][edgeagree.sweep.write_results] writes the
tables and the dataset.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import shutil
import socket
from collections.abc import Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from .._files import atomic_write_bytes, dump_json, sha256_bytes
from ..errors import ConfigError
from .chunk import ChunkOutput
from .plan import option_error

__all__ = ["SweepStore", "parquet_bytes", "write_results"]


class SweepStore:
    """The output folder of a sweep: ``sweep.json``, ``manifest.jsonl`` and ``chunks/``.

    Parameters
    ----------
    out : path
        The folder (created by [init][edgeagree.sweep.store.SweepStore.init]).
    """

    def __init__(self, out: str | Path):
        if not isinstance(out, str | os.PathLike) or not str(out).strip():
            raise option_error(
                f"expected a folder name, got {out!r}", "out",
                f"expected a folder name, got {out!r}", "--out",
            )  # fmt: skip
        self.out = Path(out)
        self.lock_path = self.out / ".sweep.lock"
        self.owner_path = self.out / ".sweep.lock.owner"
        self.meta_path = self.out / "sweep.json"
        self.manifest_path = self.out / "manifest.jsonl"
        self.chunk_dir = self.out / "chunks"
        self.traj_dir = self.out / "trajectories"

    # ------------------------------------------------------------------ sweep.json
    def stored_meta(self) -> dict[str, Any] | None:
        """The stored ``sweep.json``, or ``None`` if there is none."""
        if not self.meta_path.is_file():
            return None
        try:
            meta = json.loads(self.meta_path.read_text())
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            problem = f"cannot read {self.meta_path}: {exc}"
        else:
            problem = _meta_problem(meta)
            if not problem:
                return dict(meta)
            problem = f"{self.meta_path} is not a sweep's sweep.json: {problem}"
        raise option_error(
            f"{problem}; remove the folder or choose another out", "out",
            f"{problem}; remove the folder or choose another --out", "--out",
        )  # fmt: skip

    def stored_arguments(self) -> dict[str, Any]:
        """The arguments of [run_sweep][edgeagree.sweep.run_sweep] stored in ``sweep.json``.

        ``scenarios`` (validated again), ``grid`` (``"field=v1,v2,..."`` items), ``seeds``,
        ``streams``, ``save_trajectories``, ``tail`` and ``window``: what a resume needs
        without the user repeating them.

        Raises
        ------
        ConfigError
            When the folder holds no ``sweep.json`` (``field="out"``).
        """
        from ..scenario import scenario_from_dict

        meta = self.stored_meta()
        if meta is None:
            what = "is not there" if not self.out.exists() else "holds no sweep.json"
            raise option_error(
                f"nothing to resume in {self.out}: it {what}; start the sweep with "
                "run_sweep(scenarios, grid, seeds, out) without resume=True",
                "out",
                f"nothing to resume in {self.out}: it {what}; start the sweep with "
                f"'edgeagree sweep SCENARIO --grid FIELD=VALUES --out {self.out}' (without "
                "--resume)",
                "--out",
            )  # fmt: skip
        ident = meta["identity"]
        try:
            grid = [f"{k}={','.join(repr(v) for v in vals)}" for k, vals in ident["grid"].items()]
            return {
                "scenarios": [scenario_from_dict(s) for s in ident["scenarios"]],
                "grid": grid,
                "seeds": int(ident["seeds"]),
                "streams": ident["streams"],
                "save_trajectories": int(ident["save_trajectories"]),
                "tail": float(ident["tail"]),
                "window": tuple(ident["window"]),
            }
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            if isinstance(exc, ConfigError):
                raise
            problem = f"{self.meta_path} is not a sweep's sweep.json: its identity lacks {exc}"
            raise option_error(
                f"{problem}; remove the folder or choose another out", "out",
                f"{problem}; remove the folder or choose another --out", "--out",
            ) from None  # fmt: skip

    def check(self, identity: Mapping[str, Any], resume: bool, force: bool = False) -> None:
        """Refuse to write into a folder that is neither new, nor empty, nor this sweep's
        (unless ``force``), to overwrite another sweep, or to resume a different one."""
        meta = None if force and not resume else self.stored_meta()
        if meta is None:
            self._check_fresh(resume, force)
            return
        if not resume:
            raise option_error(
                f"{self.out} already holds a sweep; pass resume=True to complete it, or choose "
                "another out",
                "out",
                f"{self.out} already holds a sweep; complete it with --resume, or choose another "
                "--out",
                "--out",
            )
        if meta.get("identity") != json.loads(dump_json(identity)):
            diff = _diff_keys(meta.get("identity", {}), identity)
            same = "same scenarios, grid, seeds and metric settings"
            raise option_error(
                f"{self.out} holds a different sweep (differs in {diff}); resume it with the "
                f"{same}, or choose another out",
                "out",
                f"{self.out} holds a different sweep (differs in {diff}); resume it with the "
                f"{same}, or choose another --out",
                "--out",
            )

    def _check_fresh(self, resume: bool, force: bool) -> None:
        if self.out.exists() and not self.out.is_dir():
            raise ConfigError(f"{self.out} exists and is not a folder", field="out")
        ours = {self.lock_path.name, self.owner_path.name}
        foreign = sorted(p.name for p in self.out.iterdir() if p.name not in ours) if (
            self.out.is_dir() and not resume and not force
        ) else []  # fmt: skip
        if foreign:
            shown = ", ".join(foreign[:5]) + (" ..." if len(foreign) > 5 else "")
            msg = (
                f"{self.out} is not empty ({shown}) and holds no sweep (no sweep.json); a "
                "sweep writes only into a new or empty folder or its own: choose another "
            )
            raise option_error(
                msg + "out, or pass force=True to write into it", "out",
                msg + "--out, or pass --force to write into it", "--out",
            )  # fmt: skip
        if resume:
            what = "is not there" if not self.out.exists() else "holds no sweep.json"
            raise option_error(
                f"nothing to resume in {self.out}: it {what}; run without resume=True to "
                "start the sweep there",
                "resume",
                f"nothing to resume in {self.out}: it {what}; run without --resume to "
                "start the sweep there",
                "--resume",
            )

    @contextlib.contextmanager
    def lock(self) -> Iterator[None]:
        """Hold the folder's lock (``.sweep.lock``, a ``filelock.FileLock``) while the sweep
        writes; the holder's pid and host are in ``.sweep.lock.owner``.

        Raises
        ------
        ConfigError
            At once, naming the holder, if another process holds the lock.
        """
        import filelock

        created = not self.out.exists()
        self.out.mkdir(parents=True, exist_ok=True)
        lock = filelock.FileLock(self.lock_path, timeout=0)
        try:
            lock.acquire()
        except filelock.Timeout:
            owner = _read_owner(self.owner_path)
            msg = f"{self.out} is in use by another sweep ({owner}); wait for it to finish"
            raise option_error(
                msg + " or choose another out", "out", msg + " or choose another --out", "--out"
            ) from None
        try:
            self.owner_path.write_text(f"pid {os.getpid()} on host {socket.gethostname()}\n")
            yield
        finally:
            with contextlib.suppress(OSError):
                self.owner_path.unlink()
            lock.release()
            if created and {p.name for p in self.out.iterdir()} <= {self.lock_path.name}:
                with contextlib.suppress(OSError):  # refused before anything was written
                    self.lock_path.unlink(missing_ok=True)
                    self.out.rmdir()

    def clear(self) -> None:
        """Remove this folder's sweep files (``force`` over an old sweep); others are kept."""
        for path in (self.meta_path, self.manifest_path):
            path.unlink(missing_ok=True)
        for folder in (self.chunk_dir, self.traj_dir):
            shutil.rmtree(folder, ignore_errors=True)

    def init(self, identity: Mapping[str, Any], chunk_size: int) -> None:
        """Create the folder and write ``sweep.json`` (kept if it is already there)."""
        self.out.mkdir(parents=True, exist_ok=True)
        if not self.meta_path.is_file():  # first: a folder with anything else is this sweep's
            meta = {"identity": identity, "chunk_size": chunk_size}
            atomic_write_bytes(self.meta_path, dump_json(meta, indent=1).encode())
        self.chunk_dir.mkdir(exist_ok=True)
        for stale in self.chunk_dir.glob(".tmp-*"):
            stale.unlink(missing_ok=True)

    # ------------------------------------------------------------------ chunks
    def chunk_path(self, key: str) -> Path:
        """File of chunk ``key``."""
        return self.chunk_dir / f"{key}.parquet"

    def manifest(self) -> dict[str, dict[str, Any]]:
        """The last manifest entry of each chunk (a torn last line is ignored)."""
        entries: dict[str, dict[str, Any]] = {}
        if not self.manifest_path.is_file():
            return entries
        for line in self.manifest_path.read_text(errors="replace").splitlines():
            with contextlib.suppress(json.JSONDecodeError, KeyError, TypeError):
                entry = json.loads(line)
                entries[entry["chunk"]] = entry
        return entries

    def intact_chunks(self, keys: Sequence[str]) -> set[str]:
        """The chunks of ``keys`` whose files exist and match the manifest's SHA-256."""
        manifest, ok = self.manifest(), set()
        for key in keys:
            entry = manifest.get(key)
            if entry is None or not _matches(self.out / entry["file"], entry["sha256"]):
                continue
            traj = entry.get("trajectories")
            if traj is not None and not _matches(self.out / traj["file"], traj["sha256"]):
                continue
            ok.add(key)
        return ok

    def write_chunk(self, output: ChunkOutput) -> dict[str, Any]:
        """Store one chunk atomically, then append its manifest entry (fsync'ed)."""
        data = parquet_bytes(output.table)
        path = self.chunk_path(output.key)
        atomic_write_bytes(path, data)
        entry: dict[str, Any] = {
            "chunk": output.key,
            "file": str(path.relative_to(self.out)),
            "sha256": sha256_bytes(data),
            "runs": len(output.table),
            "seconds": round(output.seconds, 4),
        }
        if output.trajectories is not None:
            entry["trajectories"] = self._write_traj(output)
        self._append(entry)
        return entry

    def _write_traj(self, output: ChunkOutput) -> dict[str, str]:
        self.traj_dir.mkdir(exist_ok=True)
        data = bytes(output.trajectories.to_netcdf(engine="h5netcdf"))
        path = self.traj_dir / f"{output.key}.nc"
        atomic_write_bytes(path, data)
        return {"file": str(path.relative_to(self.out)), "sha256": sha256_bytes(data)}

    def _append(self, entry: Mapping[str, Any]) -> None:
        with open(self.manifest_path, "a") as fh:
            fh.write(dump_json(entry, indent=None, sort_keys=True) + "\n")
            fh.flush()
            os.fsync(fh.fileno())

    def read_chunk(self, key: str) -> pd.DataFrame:
        """The metrics table of a stored chunk."""
        return pd.read_parquet(self.chunk_path(key))


def _meta_problem(meta: Any) -> str:
    """What is wrong with the shape of a ``sweep.json`` (``""``: nothing)."""
    if not isinstance(meta, dict):
        return f"expected a JSON object, got {type(meta).__name__}"
    if not isinstance(meta.get("identity"), dict):
        return "expected an 'identity' object"
    size = meta.get("chunk_size")
    if isinstance(size, bool) or not isinstance(size, int) or size < 1:
        return f"expected 'chunk_size' an integer >= 1, got {size!r}"
    return ""


def _read_owner(path: Path) -> str:
    try:
        return path.read_text().strip() or "holder unknown"
    except OSError:
        return "holder unknown"


def _matches(path: Path, sha: str) -> bool:
    try:
        return sha256_bytes(path.read_bytes()) == sha
    except OSError:
        return False


def _diff_keys(a: Mapping[str, Any], b: Mapping[str, Any]) -> list[str]:
    b = json.loads(dump_json(b))
    return sorted(k for k in set(a) | set(b) if a.get(k) != b.get(k))


def parquet_bytes(table: pd.DataFrame) -> bytes:
    """``table`` as Parquet file content (no index)."""
    buf = io.BytesIO()
    table.to_parquet(buf, index=False)
    return buf.getvalue()


def write_results(out: Path, runs: pd.DataFrame, summary: pd.DataFrame, ds: Any) -> list[Path]:
    """Write ``runs.parquet``, ``runs.csv``, ``summary.csv`` and ``results.nc`` atomically."""
    files = {
        "runs.parquet": parquet_bytes(runs),
        "runs.csv": runs.to_csv(index=False).encode(),
        "summary.csv": summary.to_csv(index=False).encode(),
        "results.nc": bytes(ds.to_netcdf(engine="h5netcdf")),
    }
    for name, data in files.items():
        atomic_write_bytes(out / name, data)
    return [out / name for name in files]
