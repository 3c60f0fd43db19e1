"""The campaign's Dask side: a cluster to run on, and batches streamed through it in bounded memory.

``session`` yields a Client: of a LocalCluster started here (one single-threaded worker process per
core by default), or of the scheduler at --scheduler, reached within --timeout and with at least one
live worker within --timeout. ``stream`` submits batches lazily, at most WINDOW_PER_WORKER per live
worker not yet consumed, and hands each result over as it arrives; so neither the workers nor this
process ever hold more than a few batches, whatever the number of scenarios.

Failures of the cluster are ``ClusterError`` (one paragraph, exit 3): a scheduler that cannot be
reached, a scheduler lost mid-run, no live worker for --timeout, a batch that killed its workers.
Dask's own log lines are silenced (PAM_FTC_TRACEBACK=1 shows them). On an interrupt the local
workers are killed at once, so that Ctrl-C stops the run within a second.
"""
from __future__ import annotations

import concurrent.futures
import contextlib
import logging
import os
import signal
import time
from typing import Callable, Iterator

WINDOW_PER_WORKER = 2     # batches submitted and not yet consumed, per live worker
POLL = 0.25               # s between checks of the cluster while no batch completes


class ClusterError(Exception):
    """The Dask cluster failed; the message says what and what to do (exit 3)."""


def _quiet() -> None:
    """Silence Dask's log records in this process (they carry tracebacks); our message says what failed."""
    if os.environ.get("PAM_FTC_TRACEBACK"):
        return
    import distributed  # noqa: F401  (configures its loggers on import: silence them after that)
    roots = ("distributed", "tornado", "asyncio", "bokeh")
    for name in [*roots, *list(logging.root.manager.loggerDict)]:
        if name.split(".")[0] in roots:
            logger = logging.getLogger(name)
            logger.setLevel(logging.CRITICAL + 1)
            logger.handlers = [logging.NullHandler()]
            logger.propagate = False


def live_workers(client) -> int:
    """Workers the scheduler knows now (0 when it cannot say)."""
    try:
        return len(client.nthreads())
    except Exception:           # a lost scheduler: closed comm, closed client, cancelled call
        return 0


def _await_workers(client, where: str, timeout: float) -> None:
    deadline = time.monotonic() + timeout
    while live_workers(client) == 0:
        if client.status != "running":
            raise ClusterError(f"lost the Dask scheduler at {where} while waiting for its workers")
        if time.monotonic() > deadline:
            raise ClusterError(f"the Dask scheduler at {where} has no live worker (waited {timeout:g} s, --timeout); "
                               f"start one with `dask worker {where}`")
        time.sleep(POLL)


def _kill_local(cluster) -> None:
    """SIGKILL the LocalCluster's worker processes (ours), their nannies told not to restart them: a fast
    stop on an interrupt."""
    nannies = list(getattr(cluster, "workers", {}).values())
    for w in nannies:
        with contextlib.suppress(Exception):
            w.close_gracefully(reason="pam-ftc-interrupted")
    for w in nannies:
        with contextlib.suppress(Exception):
            os.kill(w.pid, signal.SIGKILL)


def _local(workers: int):
    """A LocalCluster whose worker processes ignore SIGINT (they inherit SIG_IGN from here), so that a
    terminal's Ctrl-C, sent to the whole process group, reaches only this process, which stops them."""
    from dask.distributed import LocalCluster
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        return LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                            worker_dashboard_address=None, host="127.0.0.1",
                            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},   # its HTTP server: any free port
                            silence_logs=False if os.environ.get("PAM_FTC_TRACEBACK") else logging.CRITICAL)
    finally:
        signal.signal(signal.SIGINT, previous)


def _connect(target, where: str, timeout: float):
    from dask.distributed import Client
    try:
        return Client(target, timeout=timeout)
    except (OSError, TimeoutError) as exc:
        why = str(exc).splitlines()[0][:160] if str(exc) else type(exc).__name__
        raise ClusterError(f"cannot reach the Dask scheduler at {where} within {timeout:g} s (--timeout): {why}; "
                           "start one with `dask scheduler` and a worker with `dask worker tcp://HOST:8786`, or "
                           "leave out --scheduler for a local cluster") from None


@contextlib.contextmanager
def session(scheduler: str | None, workers: int | None, timeout: float) -> Iterator:
    """A connected Client with at least one live worker (module docstring)."""
    _quiet()
    cluster, client = None, None
    if scheduler is None:
        cluster = _local(workers or os.cpu_count() or 1)
    where = scheduler or "the local cluster"
    try:
        client = _connect(cluster if cluster is not None else scheduler, where, timeout)
        _await_workers(client, where, timeout)
        yield client
    except KeyboardInterrupt:      # stop now: the local workers die, nothing waits for a clean close
        _kill_local(cluster)
        _close(client, cluster, 0.5)
        if cluster is not None:
            cluster.shutdown_on_close = False     # nothing for Dask's exit handler to wait for
        raise
    except BaseException:
        _kill_local(cluster)
        _close(client, cluster, 1)
        raise
    _close(client, cluster, 5)


def _close(client, cluster, timeout: float) -> None:
    with contextlib.suppress(Exception):
        if client is not None:
            client.close(timeout=timeout)
    with contextlib.suppress(Exception):
        if cluster is not None:
            cluster.close(timeout=timeout)


def stream(client, n_batches: int, submit: Callable[[int], object], where: str, timeout: float,
           held: Callable[[], int] = lambda: 0) -> Iterator:
    """Results of batches 0..n_batches-1 as they complete (any order); submit(i) returns batch i's future.

    At most WINDOW_PER_WORKER x (live workers) batches are out: submitted and not yet consumed, or
    consumed and still held by the consumer (``held()``: e.g. results waiting for an earlier batch to
    be written). With no live worker for `timeout` seconds, or the scheduler lost, raises ClusterError."""
    from dask.distributed import KilledWorker, wait
    pending, nxt, alone_since = set(), 0, None
    workers = live_workers(client)
    while nxt < n_batches or pending:
        while nxt < n_batches and len(pending) + held() < WINDOW_PER_WORKER * max(workers, 1):
            pending.add(submit(nxt))
            nxt += 1
        try:
            done, _ = wait(list(pending), timeout=POLL, return_when="FIRST_COMPLETED")
        except TimeoutError:
            done = set()
        except concurrent.futures.CancelledError:      # distributed's FuturesCancelledError: scheduler gone
            raise ClusterError(f"lost the Dask scheduler at {where} mid-run (the results so far are discarded)"
                               ) from None
        for fut in done:
            pending.discard(fut)
            try:
                res = fut.result()
            except concurrent.futures.CancelledError:
                raise ClusterError(f"lost the Dask scheduler at {where} mid-run (the results so far are discarded)"
                                   ) from None
            except KilledWorker as exc:
                raise ClusterError(f"a batch of the campaign killed the workers that ran it ({exc}); "
                                   "a smaller --batch needs less memory per worker") from None
            fut.release()
            yield res
        if client.status != "running":
            raise ClusterError(f"lost the Dask scheduler at {where} mid-run (the results so far are discarded)")
        if not done:
            workers = live_workers(client)
            if workers:
                alone_since = None
            elif alone_since is None:
                alone_since = time.monotonic()
            elif time.monotonic() - alone_since > timeout:
                raise ClusterError(f"every worker of the Dask scheduler at {where} is gone: no live worker for "
                                   f"{timeout:g} s (--timeout); start one with `dask worker {where}` and run again")
