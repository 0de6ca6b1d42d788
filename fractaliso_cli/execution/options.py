"""How a run is executed, resolved once from the config and the command line."""

from __future__ import annotations

from dataclasses import dataclass

from .chunks import CHUNK_SECONDS


@dataclass(frozen=True)
class Execution:
    """Cores (0: all), chunk size (0: sized by time, ``chunk_seconds`` a chunk), the Dask
    scheduler or cluster, progress.

    Results do not depend on any of these; :meth:`chunked` gives them as the keyword arguments
    of :func:`engine.run_chunked` and the functions built on it.
    """

    workers: int = 0
    chunk_size: int = 0
    chunk_seconds: float = CHUNK_SECONDS
    scheduler: str | None = None
    cluster: dict | None = None
    progress: bool = True

    def chunked(self) -> dict:
        return {"workers": self.workers, "chunk_size": self.chunk_size,
                "chunk_seconds": self.chunk_seconds,
                "scheduler": self.scheduler, "cluster": self.cluster,
                "progress": self.progress}
