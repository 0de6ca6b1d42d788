"""Lane kernels compiled in a background process while their batches run on one lane.

A batch with ``lanes="auto"`` whose lane kernel is not compiled yet (neither in this process
nor in numba's disk cache) runs on the one-lane kernel, which gives bitwise the same numbers,
while a child process compiles the lane kernel into numba's disk cache; later batches (chunks)
load it from there and run on the lanes once the child has finished.  ``lanes = 8`` (or
$FRACTALISO_LANES=8) keeps the compile in the foreground.

The child (``python -m fractaliso_cli.integrate.warmup``, sent the model, method, lane count,
observable, kernel name and argument types by pickle) is detached from the run: the run
neither waits for it nor shares its interpreter's lock with it, and it finishes and saves the
kernel after the run has ended, so that the next run starts on the lanes.  It runs at a lower
priority (nice 10), and the children of every run on this machine compile one at a time, in
turn, on a lock file beside the kernels (``warmup.lock``, held while compiling, released by the
system when a child dies); what a child says goes to ``warmup.log`` there.
"""

from __future__ import annotations

import logging
import os
import pickle
import subprocess
import sys
import threading
import time

LOG = logging.getLogger("fractaliso")
_LOCK = threading.Lock()
_CHILDREN: dict[object, object] = {}
"""Kernel -> the child compiling it (anything with ``poll()``): one per kernel and process."""
NICE = 10


def cached_on_disk(kernel) -> bool:
    """Whether numba's disk cache holds an overload of the dispatcher ``kernel``: its index
    (for this numba version and source stamp) names a data file that exists.  It reads
    numba's private ``_cache._cache_file`` and says False where that is missing; a wrong False
    costs one batch on one lane (the child then loads the kernel from the cache)."""
    cache = getattr(kernel, "_cache", None)
    try:
        entries = cache._cache_file._load_index()
        return any(os.path.exists(os.path.join(cache.cache_path, name))
                   for name in entries.values())
    except Exception:  # noqa: BLE001 (a numba without this layout: treat as not cached)
        return False


def ready(kernel) -> bool:
    """Whether ``kernel`` runs without compiling first: compiled in this process
    (``signatures``) or in numba's disk cache, and no child of this process still compiling
    it."""
    with _LOCK:
        child = _CHILDREN.get(kernel)
    if child is not None and child.poll() is None:
        return False
    return bool(kernel.signatures) or cached_on_disk(kernel)


def compile_behind(kernel, one, args: tuple, label: str, request: tuple) -> None:
    """Compile (or load) the one-lane kernel ``one`` for ``args`` here, then start a child
    compiling ``kernel`` for the same argument types; once per kernel and process (a child
    that could not compile it is not started again).  ``request``: (model, method, lanes,
    observable or None, kernel name), what the child needs to find ``kernel``."""
    with _LOCK:
        if kernel in _CHILDREN:
            return
    sig = tuple(one.typeof_pyval(a) for a in args)
    one.compile(sig)
    with _LOCK:
        if kernel in _CHILDREN:
            return
        try:
            _CHILDREN[kernel] = _spawn(pickle.dumps((*request, sig)))
        except Exception:  # noqa: BLE001 (no child: the batches stay on one lane)
            LOG.debug("could not start the background compile of %s", label, exc_info=True)
            _CHILDREN[kernel] = _Finished()
            return
    LOG.info("running on one lane while the kernel %s of %s compiles in a background "
             "process (it goes on after this run; the next run starts on the lanes)",
             kernel.py_func.__name__, label)


class _Finished:
    """Stands for a child that never started."""

    def poll(self):
        return 1


def _spawn(payload: bytes):
    """Start the detached child and hand it ``payload`` on its standard input."""
    from ..models.generated import cache_dir

    log = open(cache_dir() / "warmup.log", "ab")  # noqa: SIM115 (the child inherits it)
    detach = ({"start_new_session": True} if os.name == "posix"
              else {"creationflags": getattr(subprocess, "DETACHED_PROCESS", 0)})
    # the parent's import path, so that a model defined in a module only it can see loads
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in sys.path if p)}
    try:
        child = subprocess.Popen([sys.executable, "-m", __name__,
                                  str(cache_dir() / "warmup.lock")], stdin=subprocess.PIPE,
                                 stdout=log, stderr=log, close_fds=True, env=env, **detach)
    finally:
        log.close()
    child.stdin.write(payload)
    child.stdin.close()
    return child


def wait(timeout: float | None = None) -> bool:
    """Wait for the children of this process; whether none is still running."""
    deadline = None if timeout is None else time.monotonic() + timeout
    with _LOCK:
        children = list(_CHILDREN.values())
    for child in children:
        while child.poll() is None:
            if deadline is not None and time.monotonic() > deadline:
                return False
            time.sleep(0.05)
    return True


def _hold(lock_path: str):
    """Wait for, then hold, the lock that lets one child compile at a time (POSIX; None
    elsewhere: no lock).  Only the standard library is imported before it is held, so a
    waiting child stays small."""
    try:
        import fcntl
    except ImportError:
        return None
    handle = open(lock_path, "a")  # noqa: SIM115 (held until exit)
    fcntl.flock(handle, fcntl.LOCK_EX)
    return handle


def compile_request(model, method: str, lanes: int, observable, name: str, sig: tuple):
    """Compile kernel ``name`` of the module of (model, method, lanes, observable) for the
    argument types ``sig`` (saved to numba's disk cache); the kernel."""
    from . import api
    from .lanes import slp_vectorized

    kernel = getattr(api.kernels(model, method, lanes, observable), name)
    with slp_vectorized():
        kernel.compile(sig)
    return kernel


def main() -> int:
    """The child: compile the requested kernel into numba's disk cache."""
    payload = sys.stdin.buffer.read()
    if hasattr(os, "nice"):
        os.nice(NICE)
    lock = _hold(sys.argv[1])
    model, method, lanes, observable, name, sig = pickle.loads(payload)
    t0 = time.perf_counter()
    compile_request(model, method, lanes, observable, name, sig)
    print(f"{time.strftime('%Y-%m-%d %H:%M:%S')} {model.name} {method} {lanes} lanes "
          f"{name}: ready in {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    del lock
    return 0


if __name__ == "__main__":
    sys.exit(main())
