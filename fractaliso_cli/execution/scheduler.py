"""Whether a Dask scheduler answers: its protocol handshake, bounded in time.

distributed's own connect reads the scheduler's handshake without a time limit, so a socket
that accepts a connection and never answers (a stopped or overloaded scheduler, another
service on the port) would keep a run waiting indefinitely.
"""

from __future__ import annotations

import asyncio
import threading

CONNECT_TIMEOUT_S = 5.0  # how long a scheduler may take to accept a connection and answer


class SchedulerSilent(OSError):
    """The address accepted a connection but sent no Dask handshake within the timeout."""


def handshake(address: str, timeout: float) -> None:
    """Connect to the scheduler at ``address`` and read its handshake within ``timeout``
    seconds; raise SchedulerSilent if it does not answer, OSError if it cannot be reached.

    Runs in a thread of its own, so that it works under a running event loop (a notebook).
    """
    from distributed.comm import connect  # imported here: the import is not part of the wait
    from distributed.security import Security

    args = Security().get_connection_args("client")
    box: list = []

    def attempt() -> None:
        try:
            asyncio.run(_handshake(connect, address, timeout, args))
        except BaseException as exc:
            box.append(exc)
        else:
            box.append(None)

    thread = threading.Thread(target=attempt, daemon=True, name="fractaliso-handshake")
    thread.start()
    thread.join(timeout + 1.0)
    if not box:  # the event loop itself did not come back
        raise SchedulerSilent(f"no handshake within {timeout:g} s")
    if box[0] is not None:
        raise box[0]


async def _handshake(connect, address: str, timeout: float, args: dict) -> None:
    try:
        comm = await asyncio.wait_for(connect(address, timeout=timeout, **args), timeout)
    except asyncio.TimeoutError:
        raise SchedulerSilent(f"no handshake within {timeout:g} s") from None
    await comm.close()
