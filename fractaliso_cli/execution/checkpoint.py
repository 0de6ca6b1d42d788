"""Checkpoints: finished chunks saved as they arrive, so an interrupted run keeps them.

The checkpoint of ``outputs/<name>.h5`` is the folder ``outputs/.<name>.h5.chunks/``: a
``manifest.json`` (the resolved config, its fingerprint, the number of rows, the package
version, the fingerprint of the code: chunks of other code are never resumed) and one
``<start>-<stop>.npz`` per finished chunk of rows [start, stop), each written to a temporary
name and renamed, so a kill at any moment leaves only whole chunks.  No chunk size is pinned:
a resumed run loads the finished ranges and computes the missing rows in chunks of its own
sizes.  The final result write folds the chunks in and removes the folder.

Each chunk carries its rows, the config fingerprint, the package version and a SHA-256 of its
arrays: a truncated, corrupted or foreign chunk (other rows, another config) is recomputed,
with a warning naming the file.  The fingerprint covers what changes the numbers: ``plot`` and
``description`` may change between an interrupted run and its resume.  A checkpoint of an
older format (chunks named by index) is refused; ``--fresh`` discards it.  ``outputs/.<name>
.h5.lock`` (pid, host) keeps a second run from writing the same checkpoint concurrently; a
lock left by a process that no longer runs is taken over.
"""

from __future__ import annotations

import datetime as _dt
import hashlib
import json
import os
import shutil
import socket
import sys
from pathlib import Path

import numpy as np

from .. import __version__
from ..fingerprint import code_fingerprint

MANIFEST = "manifest.json"
# 3: chunks named <start>-<stop>.npz with __meta__ (rows, fingerprint, version, checksum);
# 2: named by chunk index, one chunk size per checkpoint; 1: bare arrays.  Only 3 is resumed.
FORMAT = 3
META = "__meta__"
# Tables that do not change the numbers: a resume accepts edits to them.
PRESENTATION = ("plot", "description")


class CheckpointMismatch(ValueError):
    """The checkpoint was written for another config; ``field`` names the first difference."""

    def __init__(self, field: str, old, new, folder: Path):
        self.field = field
        super().__init__(
            f"field '{field}': the checkpoint in {folder} was made with {field} = {old!r}, the "
            f"config now has {new!r}; run with --fresh to discard the checkpoint, or restore the "
            f"config to resume")


class CheckpointOfOtherCode(CheckpointMismatch):
    """The checkpoint's chunks were computed by other code (another code fingerprint)."""

    def __init__(self, old: str | None, new: str, folder: Path):
        self.field = "code"
        made = (f"by other code (fingerprint {old}; this code is {new})" if old else
                "before checkpoints recorded the code that computed them")
        ValueError.__init__(
            self, f"the checkpoint in {folder} was computed {made}; its chunks cannot be "
            f"mixed with this code's: run with --fresh to discard the checkpoint, or resume "
            f"with the code that made it")


class CheckpointOfOldFormat(CheckpointOfOtherCode):
    """The checkpoint was written by an older version of the tool, in another format."""

    def __init__(self, found, folder: Path):
        self.field = "code"
        ValueError.__init__(
            self, f"the checkpoint in {folder} was written by an older version of fractaliso "
            f"(checkpoint format {found}; this version reads format {FORMAT}, chunks named by "
            f"their rows); it cannot be resumed: run with --fresh to discard it and start over")


class CheckpointLocked(CheckpointMismatch):
    """Another live run writes this checkpoint (the CLI exits with code 2)."""

    def __init__(self, lock: Path, owner: dict):
        self.field = "--out"
        self.lock = lock
        ValueError.__init__(
            self, f"option '--out': another fractaliso run (pid {owner.get('pid')} on "
            f"{owner.get('host')}, started {owner.get('started', '?')}) is computing into "
            f"{lock.parent}; wait for it to finish, give another --out, or, if that run is no "
            f"longer alive, delete {lock}")


def fingerprint(resolved: dict) -> str:
    return hashlib.sha256(json.dumps(resolved, sort_keys=True).encode()).hexdigest()


def _drop_unset(d):
    if isinstance(d, dict):
        return {k: _drop_unset(v) for k, v in d.items() if v is not None}
    if isinstance(d, list):
        return [_drop_unset(v) for v in d]
    return d


def computed_part(resolved: dict) -> dict:
    """The config as far as it decides the numbers: unset fields and PRESENTATION dropped."""
    return _drop_unset({k: v for k, v in resolved.items() if k not in PRESENTATION})


def _flatten(d, prefix=""):
    out = {}
    if isinstance(d, dict):
        for k, v in d.items():
            out.update(_flatten(v, f"{prefix}{k}."))
    else:
        out[prefix.rstrip(".")] = d
    return out


def first_difference(old: dict, new: dict) -> tuple[str, object, object]:
    a, b = _flatten(old), _flatten(new)
    for key in sorted(set(a) | set(b)):
        if a.get(key, "<unset>") != b.get(key, "<unset>"):
            return key, a.get(key, "<unset>"), b.get(key, "<unset>")
    return "(unknown)", None, None


def checkpoint_folder(result_path: Path) -> Path:
    return result_path.with_name(f".{result_path.name}.chunks")


def lock_path(result_path: Path) -> Path:
    return Path(result_path).with_name(f".{Path(result_path).name}.lock")


def remove_checkpoint(result_path: Path) -> None:
    """Drop the checkpoint of ``result_path`` once the result file holds its chunks."""
    shutil.rmtree(checkpoint_folder(Path(result_path)), ignore_errors=True)


def _warn(message: str) -> None:
    print(f"fractaliso: warning: {message}", file=sys.stderr, flush=True)


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's live process
        return True
    except OSError:
        return False
    return True


class RunLock:
    """``.<result>.lock``: created exclusively; a lock whose process is gone is taken over."""

    def __init__(self, path: Path):
        self.path = path
        self.held = False

    def acquire(self) -> RunLock:
        me = {"pid": os.getpid(), "host": socket.gethostname(),
              "started": _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")}
        self.path.parent.mkdir(parents=True, exist_ok=True)
        for _ in range(3):
            try:
                fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
            except FileExistsError:
                try:
                    owner = json.loads(self.path.read_text() or "{}")
                except (OSError, ValueError):
                    owner = {}
                pid, host = owner.get("pid"), owner.get("host")
                stale = (not isinstance(pid, int) or pid == os.getpid()
                         or (host == me["host"] and not _alive(pid)))
                if not stale:
                    raise CheckpointLocked(self.path, owner) from None
                if isinstance(pid, int) and pid != os.getpid():
                    _warn(f"taking over the lock {self.path} of process {pid}, which is no "
                          "longer running")
                self.path.unlink(missing_ok=True)
                continue
            with os.fdopen(fd, "w") as f:
                json.dump(me, f)
            self.held = True
            return self
        raise CheckpointLocked(self.path, {"pid": "?", "host": "?"})

    def release(self) -> None:
        if self.held:
            try:
                owner = json.loads(self.path.read_text())
                if owner.get("pid") == os.getpid():
                    self.path.unlink(missing_ok=True)
            except (OSError, ValueError):
                pass
            self.held = False


def _checksum(arrays: dict[str, np.ndarray]) -> str:
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


class Checkpoint:
    """Chunks of one run on disk (see module docstring)."""

    def __init__(self, folder: Path, manifest: dict, lock: RunLock | None = None):
        self.folder = folder
        self.manifest = manifest
        self.lock = lock

    @property
    def fingerprint(self) -> str:
        return self.manifest["fingerprint"]

    @property
    def n_items(self) -> int:
        return int(self.manifest["n_items"])

    @classmethod
    def open(cls, result_path: Path, resolved: dict, *, n_items: int,
             fresh: bool = False) -> Checkpoint:
        """Open the checkpoint of ``result_path`` for this run, or start a new one.

        An existing checkpoint for another config raises CheckpointMismatch (unless
        ``fresh``), one of an older format CheckpointOfOldFormat; its finished chunks stay
        valid whatever the chunking of this run.  Another live run on the same result raises
        CheckpointLocked.
        """
        lock = RunLock(lock_path(Path(result_path))).acquire()
        try:
            return cls._open(result_path, resolved, n_items, fresh, lock)
        except BaseException:
            lock.release()
            raise

    @classmethod
    def _open(cls, result_path, resolved, n_items, fresh, lock) -> Checkpoint:
        folder = checkpoint_folder(Path(result_path))
        if fresh and folder.exists():
            shutil.rmtree(folder)
        part = computed_part(resolved)
        manifest = _read_manifest(folder)
        if manifest is None:
            return cls(folder, _new_manifest(folder, part, n_items), lock)
        _check_resumable(manifest, part, n_items, folder)
        for stale in folder.glob(".*.tmp.npz"):  # a save cut short by a kill
            stale.unlink(missing_ok=True)
        return cls(folder, manifest, lock)

    def close(self) -> None:
        """Release the run lock (the chunks stay until the result is written)."""
        if self.lock is not None:
            self.lock.release()

    def done(self) -> list[tuple[int, int]]:
        """The row ranges [start, stop) of the chunk files there, in order of start."""
        return sorted(rows for p in self.folder.glob("*.npz")
                      if (rows := _rows_of(p.stem)) is not None)

    def path(self, start: int, stop: int) -> Path:
        return self.folder / f"{start}-{stop}.npz"

    def save(self, start: int, stop: int, arrays: dict[str, np.ndarray]) -> None:
        """Write the chunk of rows [start, stop) (to a temporary name, then renamed)."""
        meta = {"start": start, "stop": stop, "fingerprint": self.fingerprint,
                "version": __version__, "sha256": _checksum(arrays)}
        tmp = self.folder / f".{start}-{stop}.{os.getpid()}.tmp.npz"
        np.savez(tmp, **arrays, **{META: np.array(json.dumps(meta))})
        os.replace(tmp, self.path(start, stop))

    def load_finished(self, fields) -> list[tuple[int, int, dict[str, np.ndarray]]]:
        """(start, stop, arrays) of every usable chunk, in row order and without overlaps: a
        chunk that is not usable (:meth:`load_valid`), lies outside the run's rows or
        overlaps an earlier one is removed, after a warning naming it, and recomputed."""
        found, covered = [], 0
        for start, stop in self.done():
            if start < covered or stop > self.n_items:
                _warn(f"checkpoint chunk {self.path(start, stop)} overlaps another or lies "
                      f"outside the run's {self.n_items} rows; recomputing its rows")
                self.path(start, stop).unlink(missing_ok=True)
                continue
            arrays = self.load_valid(start, stop, fields)
            if arrays is not None:
                found.append((start, stop, arrays))
                covered = stop
        return found

    def load_valid(self, start: int, stop: int, fields) -> dict[str, np.ndarray] | None:
        """The chunk's arrays if the file is whole and belongs to these rows and config;
        otherwise None, after a warning naming the file, which is removed (to recompute)."""
        path = self.path(start, stop)
        try:
            with np.load(path, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files if k != META}
                meta = json.loads(str(data[META])) if META in data.files else None
        except Exception as exc:  # truncated, empty, bad zip or CRC, not an npz at all
            arrays, why = None, f"unreadable ({type(exc).__name__}: {exc})"
        else:
            why = self._unusable(meta, arrays, start, stop, fields)
        if why is None:
            return arrays
        _warn(f"checkpoint chunk {path} is not usable ({why}); recomputing it")
        path.unlink(missing_ok=True)
        return None

    def _unusable(self, meta, arrays, start, stop, fields) -> str | None:
        """Why a chunk file read whole cannot be used, or None."""
        if meta is None:
            return "it carries no rows, fingerprint or checksum"
        if (meta.get("start"), meta.get("stop")) != (start, stop):
            return f"it holds rows {meta.get('start')}-{meta.get('stop')}, not {start}-{stop}"
        if meta.get("fingerprint") != self.fingerprint:
            return "it was computed for another config"
        if meta.get("sha256") != _checksum(arrays):
            return "its checksum does not match (corrupted)"
        if any(name not in arrays or arrays[name].shape[:1] != (stop - start,)
               for name in fields):
            return "its arrays do not match the chunk's rows or fields"
        return None


def _rows_of(stem: str) -> tuple[int, int] | None:
    """(start, stop) of a chunk file named ``<start>-<stop>.npz``; None for other names."""
    start, dash, stop = stem.partition("-")
    if dash and start.isdigit() and stop.isdigit() and int(start) < int(stop):
        return int(start), int(stop)
    return None


def _read_manifest(folder: Path) -> dict | None:
    """The manifest there, or None: none yet, or unreadable (then the folder is cleared)."""
    path = folder / MANIFEST
    if not path.exists():
        return None
    try:
        manifest = json.loads(path.read_text())
        manifest["fingerprint"], manifest["n_items"], manifest["config"]
    except (OSError, ValueError, KeyError, TypeError):
        _warn(f"the checkpoint manifest {path} is unreadable; starting the checkpoint afresh")
        shutil.rmtree(folder, ignore_errors=True)
        return None
    return manifest


def _check_resumable(manifest: dict, part: dict, n_items: int, folder: Path) -> None:
    """Raise unless the checkpoint's chunks can be resumed by this run."""
    if manifest.get("format", 1) != FORMAT:
        raise CheckpointOfOldFormat(manifest.get("format", 1), folder)
    if manifest["fingerprint"] != fingerprint(part):
        field, old, new = first_difference(computed_part(manifest["config"]), part)
        raise CheckpointMismatch(field, old, new, folder)
    if manifest.get("code_fingerprint") != code_fingerprint():
        raise CheckpointOfOtherCode(manifest.get("code_fingerprint"), code_fingerprint(),
                                    folder)
    if manifest["n_items"] != n_items:
        raise CheckpointMismatch("n_items", manifest["n_items"], n_items, folder)


def _new_manifest(folder: Path, part: dict, n_items: int) -> dict:
    folder.mkdir(parents=True, exist_ok=True)
    manifest = {"format": FORMAT, "fingerprint": fingerprint(part), "config": part,
                "n_items": n_items, "version": __version__,
                "code_fingerprint": code_fingerprint()}
    tmp = folder / f".{MANIFEST}.{os.getpid()}.tmp"
    tmp.write_text(json.dumps(manifest, indent=1, sort_keys=True))
    os.replace(tmp, folder / MANIFEST)
    return manifest


class LevelStore:
    """The finished levels of a study, kept beside its result in
    ``.<result>.levels/<fingerprint>/`` so that a study re-run with more settings (a longer
    horizon, a larger n_pt, another set A) reuses them and continues from their stored end
    states.  The fingerprint covers the config outside the study's list of settings, so a quick
    and a full profile, or an edited config, each get their own store.  Unlike chunk checkpoints
    the store is kept after the result is written; ``fresh`` discards every store of the
    result."""

    def __init__(self, folder: Path):
        self.folder = folder

    @classmethod
    def open(cls, result_path: Path, resolved: dict, *, fresh: bool = False) -> LevelStore:
        root = cls.root(result_path)
        if fresh and root.exists():
            shutil.rmtree(root)
        fp = fingerprint(resolved)
        folder = root / fp[:16]
        manifest_path = folder / MANIFEST
        if not manifest_path.exists():
            folder.mkdir(parents=True, exist_ok=True)
            tmp = folder / f".{MANIFEST}.{os.getpid()}.tmp"
            tmp.write_text(json.dumps({"fingerprint": fp, "config": resolved}, indent=1,
                                      sort_keys=True))
            os.replace(tmp, manifest_path)
        return cls(folder)

    def level_path(self, key: str) -> Path:
        """A result-like path whose chunk checkpoint holds the level while it is computed."""
        return self.folder / f"{key}.h5"

    def load(self, key: str) -> dict[str, np.ndarray] | None:
        path = self.folder / f"{key}.npz"
        if not path.exists():
            return None
        with np.load(path) as data:
            return {k: data[k] for k in data.files}

    def save(self, key: str, arrays: dict[str, np.ndarray], checkpoint: str | None = None
             ) -> None:
        """Store a finished level and drop the chunk checkpoint it was computed under."""
        tmp = self.folder / f".{key}.{os.getpid()}.tmp.npz"
        np.savez(tmp, **arrays)
        os.replace(tmp, self.folder / f"{key}.npz")
        remove_checkpoint(self.level_path(checkpoint or key))

    @staticmethod
    def root(result_path: Path) -> Path:
        """The folder holding every store of ``result_path``."""
        return Path(result_path).with_name(f".{Path(result_path).name}.levels")
