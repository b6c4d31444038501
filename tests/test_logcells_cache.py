"""The logarithmic map's tables kept on disk (`edgeagree.kernels.logcells.cache_dir`).

A process that finds them loads them instead of building them (so a short logarithmic run
gets the table lookup too); what it loads is exactly what it would build; a damaged, foreign
or stale file is never used; an unwritable folder or ``EDGEAGREE_CACHE_DIR=off`` costs
nothing but the speed-up.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest

from edgeagree.kernels import logcells

DELTA = 0.37  # a step no other test builds tables for


@pytest.fixture
def fresh(tmp_path, monkeypatch):
    """An empty cache folder and no tables in memory (before and after)."""
    monkeypatch.setenv(logcells.CACHE_ENV, str(tmp_path))
    logcells.cells_for.cache_clear()
    built = set(logcells._BUILT)
    logcells._BUILT.discard(DELTA)
    yield tmp_path
    logcells.cells_for.cache_clear()
    logcells._BUILT.clear()
    logcells._BUILT.update(built)


def _forget():
    logcells.cells_for.cache_clear()
    logcells._BUILT.discard(DELTA)


def _same(a, b):
    return all(
        np.array_equal(getattr(a, k), getattr(b, k))
        for k in ("bucket", "bound", "level", "shift", "offset", "delta")
    )


def _no_build(monkeypatch):
    def refuse(delta):
        raise AssertionError("built the tables instead of loading them")

    monkeypatch.setattr(logcells, "_transitions", refuse)


def test_built_tables_are_kept_and_loaded_unchanged(fresh, monkeypatch):
    assert not logcells.worth_building(DELTA, 1e3)  # nothing built, nothing on disk
    built = logcells.cells_for(DELTA)
    files = list((fresh / "logcells").glob("*.npz"))
    assert len(files) == 1 and float.fromhex(files[0].stem.split("_")[1]) == DELTA
    _forget()
    assert logcells.worth_building(DELTA, 1e3)  # on disk: worth loading for any run
    _no_build(monkeypatch)
    loaded = logcells.cells_for(DELTA)
    assert _same(loaded, built)
    a = np.random.default_rng(3).normal(0, 5, 20_000)
    assert np.array_equal(logcells.quantize_cells(a, loaded), logcells.quantize_cells(a, built))


@pytest.mark.parametrize(
    "damage",
    ["truncate", "flip", "foreign", "empty"],
)
def test_a_damaged_or_foreign_file_is_rebuilt_not_used(fresh, damage):
    built = logcells.cells_for(DELTA)
    (path,) = (fresh / "logcells").glob("*.npz")
    raw = path.read_bytes()
    if damage == "truncate":
        path.write_bytes(raw[: len(raw) // 2])
    elif damage == "flip":  # one table entry changed: the checksum no longer matches
        with np.load(path) as z:
            parts = {k: z[k].copy() for k in z.files}
        parts["level"][len(parts["level"]) // 2] *= 1.0000001
        np.savez(path, **parts)
    elif damage == "foreign":  # another step's good file (same table sizes) under this name
        other = 0.36
        assert logcells._bits(other) == logcells._bits(DELTA)
        logcells.cells_for(other)
        path.write_bytes(logcells._cache_file(other).read_bytes())
    else:
        path.write_bytes(b"")
    _forget()
    assert _same(logcells.cells_for(DELTA), built)
    _forget()  # and the rebuild replaced the file with a good one
    assert logcells._load(DELTA, logcells._bits(DELTA)) is not None


def test_stale_tables_have_another_name(fresh, monkeypatch):
    logcells.cells_for(DELTA)
    old = logcells._cache_file(DELTA)
    logcells._fingerprint.cache_clear()
    try:
        with monkeypatch.context() as m:
            m.setattr(np, "__version__", "0.0.0-other")
            assert logcells._cache_file(DELTA) != old
            assert not logcells._on_disk(DELTA)
    finally:
        logcells._fingerprint.cache_clear()
    assert logcells._cache_file(DELTA) == old


def test_unreadable_sources_mean_no_tables_on_disk(fresh, monkeypatch):
    logcells._fingerprint.cache_clear()
    try:
        with monkeypatch.context() as m:
            m.setattr(logcells.Path, "read_bytes", lambda self: (_ for _ in ()).throw(OSError()))
            assert logcells._cache_file(DELTA) is None
            assert logcells.cells_for(DELTA) is not None  # built, kept in memory
    finally:
        logcells._fingerprint.cache_clear()
    assert not any(fresh.rglob("*.npz"))


def test_off_and_unwritable_folders_keep_tables_in_memory_only(tmp_path, monkeypatch, fresh):
    monkeypatch.setenv(logcells.CACHE_ENV, "off")
    assert logcells.cache_dir() is None
    assert logcells.cells_for(DELTA) is not None
    assert not any(tmp_path.rglob("*.npz"))
    _forget()
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    monkeypatch.setenv(logcells.CACHE_ENV, str(ro))
    try:
        if os.access(ro, os.W_OK):  # root ignores the mode: nothing to test here
            pytest.skip("the folder stays writable for this user")
        assert logcells.cells_for(DELTA) is not None
        assert not any(ro.rglob("*.npz"))
    finally:
        ro.chmod(0o700)


def test_default_folder_follows_xdg_and_home(monkeypatch, tmp_path):
    monkeypatch.delenv(logcells.CACHE_ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert logcells.cache_dir() == tmp_path / "edgeagree" / "logcells"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert logcells.cache_dir() == tmp_path / "home" / ".cache" / "edgeagree" / "logcells"


def test_a_new_process_loads_the_tables_and_a_short_run_uses_them(fresh):
    logcells.cells_for(DELTA)
    code = (
        "from edgeagree.kernels import logcells\n"
        "def refuse(delta): raise SystemExit('rebuilt')\n"
        "logcells._transitions = refuse\n"
        f"print(logcells.worth_building({DELTA}, 1e3), logcells.cells_for({DELTA}).bound.size)\n"
    )
    env = {**os.environ, logcells.CACHE_ENV: str(fresh)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", str(logcells.cells_for(DELTA).bound.size)]


def test_the_folder_is_bounded_least_recently_used_first(fresh, monkeypatch):
    logcells.cells_for(DELTA)
    mine = logcells._cache_file(DELTA)
    size = mine.stat().st_size
    mine.unlink()
    _forget()
    folder = mine.parent
    old, used = folder / "old_0x1p+0.npz", folder / "used_0x1p+1.npz"
    old.write_bytes(b"x" * 1000)
    used.write_bytes(b"x" * 1000)
    os.utime(old, (1e9, 1e9))
    os.utime(used, (1.5e9, 1.5e9))
    monkeypatch.setattr(logcells, "CACHE_MAX_BYTES", size + 1500)
    logcells.cells_for(DELTA)
    # the new file and one old one fit: the least recently used one went
    assert sorted(f.name for f in folder.glob("*.npz")) == sorted([mine.name, used.name])
    # a file that is read counts as used
    os.utime(mine, (1e9, 1e9))
    _forget()
    logcells.cells_for(DELTA)
    assert mine.stat().st_mtime > time.time() - 600
