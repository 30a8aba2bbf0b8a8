"""The Dask cluster of a campaign at its edges: a scheduler's address checked and reached before
anything is made, signals held while a cluster starts or closes, local workers ended at once."""

from __future__ import annotations

import contextlib
import os
import signal

from aerotow.errors import AerotowError

#: Schemes of a Dask scheduler's address this engine connects to.
SCHEMES = ("tcp", "tls")
#: Seconds to reach a scheduler before its address is refused.
CONNECT_TIMEOUT_S = 5.0


def check_scheduler(address: str) -> str:
    """A Dask scheduler's address, ``tcp://HOST:PORT`` (or ``tls://``; ``HOST:PORT`` means tcp),
    checked in form (scheme, host, port) and then reached within ``CONNECT_TIMEOUT_S``; one
    ``AerotowError`` line otherwise, before anything is created. Returns the address in full."""
    import socket
    from urllib.parse import urlsplit

    shown = repr(address)
    if not isinstance(address, str) or not address.strip():
        raise AerotowError(f"scheduler = {shown}: needs an address, tcp://HOST:PORT")
    text = address.strip()
    if "://" not in text:
        text = f"tcp://{text}"
    try:
        parts = urlsplit(text)
        port = parts.port
    except ValueError as err:
        raise AerotowError(
            f"scheduler = {shown}: not an address ({err}); give tcp://HOST:PORT"
        ) from None
    if parts.scheme not in SCHEMES:
        raise AerotowError(
            f"scheduler = {shown}: scheme {parts.scheme!r} is not a Dask scheduler's "
            f"({', '.join(s + '://' for s in SCHEMES)}); give tcp://HOST:PORT"
        )
    host = parts.hostname
    if not host or parts.path not in ("", "/") or parts.query or parts.fragment:
        raise AerotowError(f"scheduler = {shown}: not an address; give tcp://HOST:PORT")
    if port is None or not 1 <= port <= 65535:
        raise AerotowError(
            f"scheduler = {shown}: needs a port in [1, 65535] (a scheduler listens on 8786)"
        )
    try:
        with socket.create_connection((host, port), timeout=CONNECT_TIMEOUT_S):
            pass
    except socket.gaierror as err:
        raise AerotowError(f"scheduler = {shown}: unknown host {host!r} ({err.strerror})") from None
    except TimeoutError:
        raise AerotowError(
            f"scheduler = {shown}: no answer within {CONNECT_TIMEOUT_S:g} s; is a dask "
            "scheduler running there?"
        ) from None
    except OSError as err:
        raise AerotowError(
            f"scheduler = {shown}: cannot connect ({err.strerror or err}); is a dask scheduler "
            "running there?"
        ) from None
    return f"{parts.scheme}://{parts.netloc}"


def _worker_pids(cluster) -> list[int]:
    """PIDs of a LocalCluster's worker processes (started by its nannies in this process)."""
    pids = []
    for nanny in list(cluster.workers.values()):
        proc = getattr(nanny, "process", None)
        pid = getattr(proc, "pid", None)
        if pid is not None:
            pids.append(pid)
    return pids


def kill_workers(cluster) -> None:
    """The runs in progress are dropped whole: end our workers now rather than wait for the
    nanny's graceful close (it waits 4 s for a task that will not finish)."""
    for pid in _worker_pids(cluster):
        with contextlib.suppress(OSError):
            os.kill(pid, signal.SIGKILL)
