"""Checkpoints: finished chunks saved as they arrive, so an interrupted run loses nothing.

The checkpoint of ``outputs/<name>.h5`` is the folder ``outputs/.<name>.h5.chunks/``: a
``manifest.json`` (the resolved config, its fingerprint, the chunking) and one ``<index>.npz``
per finished chunk, each written to a temporary name and renamed, so a kill at any moment
leaves only whole chunks.  The final result write folds the chunks in and removes the folder.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
from pathlib import Path

import numpy as np

MANIFEST = "manifest.json"


class CheckpointMismatch(ValueError):
    """The checkpoint was written for another config; ``field`` names the first difference."""

    def __init__(self, field: str, old, new, folder: Path):
        self.field = field
        super().__init__(
            f"field '{field}': the checkpoint in {folder} was made with {field} = {old!r}, the "
            f"config now has {new!r}; run with --fresh to discard the checkpoint, or restore the "
            f"config to resume")


def fingerprint(resolved: dict) -> str:
    return hashlib.sha256(json.dumps(resolved, sort_keys=True).encode()).hexdigest()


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


def remove_checkpoint(result_path: Path) -> None:
    """Drop the checkpoint of ``result_path`` once the result file holds its chunks."""
    shutil.rmtree(checkpoint_folder(Path(result_path)), ignore_errors=True)


class Checkpoint:
    """Chunks of one run on disk (see module docstring)."""

    def __init__(self, folder: Path, manifest: dict):
        self.folder = folder
        self.manifest = manifest

    @property
    def chunk_size(self) -> int:
        return int(self.manifest["chunk_size"])

    @classmethod
    def open(cls, result_path: Path, resolved: dict, *, n_items: int, chunk_size: int,
             fresh: bool = False) -> Checkpoint:
        """Open the checkpoint of ``result_path`` for this run, or start a new one.

        An existing checkpoint for another config raises CheckpointMismatch (unless
        ``fresh``); an existing one for this config keeps its chunk size, so its finished
        chunks stay valid.
        """
        folder = checkpoint_folder(Path(result_path))
        manifest_path = folder / MANIFEST
        if fresh and folder.exists():
            shutil.rmtree(folder)
        if manifest_path.exists():
            manifest = json.loads(manifest_path.read_text())
            if manifest["fingerprint"] != fingerprint(resolved):
                field, old, new = first_difference(manifest["config"], resolved)
                raise CheckpointMismatch(field, old, new, folder)
            if manifest["n_items"] != n_items:
                raise CheckpointMismatch("n_items", manifest["n_items"], n_items, folder)
            for stale in folder.glob(".*.tmp.npz"):  # a save cut short by a kill
                stale.unlink(missing_ok=True)
            return cls(folder, manifest)
        folder.mkdir(parents=True, exist_ok=True)
        manifest = {"fingerprint": fingerprint(resolved), "config": resolved,
                    "n_items": n_items, "chunk_size": chunk_size}
        tmp = folder / f".{MANIFEST}.{os.getpid()}.tmp"
        tmp.write_text(json.dumps(manifest, indent=1, sort_keys=True))
        os.replace(tmp, manifest_path)
        return cls(folder, manifest)

    def done(self) -> set[int]:
        return {int(p.stem) for p in self.folder.glob("*.npz") if p.stem.isdigit()}

    def save(self, index: int, arrays: dict[str, np.ndarray]) -> None:
        tmp = self.folder / f".{index}.{os.getpid()}.tmp.npz"
        np.savez(tmp, **arrays)
        os.replace(tmp, self.folder / f"{index}.npz")

    def load(self, index: int) -> dict[str, np.ndarray]:
        with np.load(self.folder / f"{index}.npz") as data:
            return {k: data[k] for k in data.files}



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
