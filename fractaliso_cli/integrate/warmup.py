"""Lane kernels compiled in the background while their batches run on one lane.

A batch with ``lanes="auto"`` whose lane kernel is not compiled yet (neither in this process
nor in numba's disk cache) runs on the one-lane kernel, which gives bitwise the same numbers,
while a thread compiles the lane kernel; later batches (chunks) run on the lanes once it is
ready.  The kernels are ``nogil``: the one-lane batch runs beside the compile, which holds the
GIL only for its Python parts, so the two overlap fully where a core is free for each; where
they share one core the compile takes about as much longer as the batches take (VdP, 2-core
znver4 with one core busy: 100 s instead of 60 s) and a large run may end before the lanes
are ready.  ``lanes = 8`` (or $FRACTALISO_LANES=8) keeps the compile in the foreground.

At exit (an ``atexit`` hook) the process waits for a compile in progress and says so on
stderr: numba saves the lane kernel to its cache once compiled, so the next run starts on the
lanes.  Without the wait the compile thread (a daemon, as the chunk workers that start it
are) would die with nothing saved (numba writes its cache only after a compile), and runs
shorter than the compile would never get past one lane.  Ctrl-C during the wait skips it.
"""

from __future__ import annotations

import atexit
import logging
import os
import sys
import threading
import time

from .lanes import slp_vectorized

LOG = logging.getLogger("fractaliso")
_LOCK = threading.Lock()
_THREADS: dict[object, threading.Thread] = {}


def cached_on_disk(kernel) -> bool:
    """Whether numba's disk cache holds an overload of the dispatcher ``kernel``: its index
    (for this numba version and source stamp) names a data file that exists.  It reads
    numba's private ``_cache._cache_file`` and says False where that is missing; a wrong False
    costs one batch on one lane (the background "compile" then loads from the cache)."""
    cache = getattr(kernel, "_cache", None)
    try:
        entries = cache._cache_file._load_index()
        return any(os.path.exists(os.path.join(cache.cache_path, name))
                   for name in entries.values())
    except Exception:  # noqa: BLE001 (a numba without this layout: treat as not cached)
        return False


def ready(kernel) -> bool:
    """Whether ``kernel`` runs without compiling first: compiled in this process
    (``signatures``) or in numba's disk cache, and not being compiled in the background."""
    with _LOCK:
        thread = _THREADS.get(kernel)
    if thread is not None:
        return not thread.is_alive()
    return bool(kernel.signatures) or cached_on_disk(kernel)


def compile_behind(kernel, one, args: tuple, label: str = "") -> None:
    """Compile (or load) the one-lane kernel ``one`` for ``args`` here, then start compiling
    ``kernel`` for the same argument types in a background thread; once per kernel, and a
    later call returns before ``one.compile``, which would wait for numba's compiler lock
    while the background compile holds it."""
    with _LOCK:
        if kernel in _THREADS:
            return
    sig = tuple(one.typeof_pyval(a) for a in args)
    one.compile(sig)
    with _LOCK:
        if kernel in _THREADS:
            return
        thread = threading.Thread(target=_compile, args=(kernel, sig, label), daemon=True,
                                  name=f"fractaliso-lanes-{kernel.py_func.__name__}")
        _THREADS[kernel] = thread
        thread.start()
    LOG.info("running on one lane while the kernel %s of %s compiles in the background",
             kernel.py_func.__name__, label)


def _compile(kernel, sig: tuple, label: str) -> None:
    from numba.core.compiler_lock import global_compiler_lock

    t0 = time.perf_counter()
    try:
        with global_compiler_lock, slp_vectorized():
            kernel.compile(sig)
    except Exception:  # noqa: BLE001 (the next batch compiles it in the foreground and raises)
        LOG.debug("background compile of %s failed", label, exc_info=True)
        return
    LOG.info("kernel %s of %s ready after %.1f s in the background",
             kernel.py_func.__name__, label, time.perf_counter() - t0)


def wait(timeout: float | None = None) -> bool:
    """Wait for the background compiles; whether none is still running."""
    with _LOCK:
        threads = list(_THREADS.values())
    deadline = None if timeout is None else time.monotonic() + timeout
    for t in threads:
        t.join(None if deadline is None else max(0.0, deadline - time.monotonic()))
    return not any(t.is_alive() for t in threads)


def _finish_at_exit() -> None:
    with _LOCK:
        if not any(t.is_alive() for t in _THREADS.values()):
            return
    print("fractaliso: finishing the background compile of the lane kernels, so that the "
          "next run starts on them (Ctrl-C skips it)", file=sys.stderr, flush=True)
    try:
        wait()
    except KeyboardInterrupt:
        pass


atexit.register(_finish_at_exit)
