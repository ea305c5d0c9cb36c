"""The executors of a sweep: local worker processes or a Dask cluster."""


from __future__ import annotations

import contextlib
import multiprocessing
import os
import signal
import sys
import threading
from typing import Any, Iterable, Iterator

from marc.sweep.points import Point, SweepExecutorError, failure_text
from marc.sweep.worker import run_point
from marc.system import supervise
from marc.system.process import die_with_parent

__all__ = ["LocalPool", "DaskPool", "sigint_blocked", "START_METHOD"]



def _worker_init(parent: int) -> None:
    """Tie a local worker to the sweep process: die with it, leave Ctrl-C to it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)     # the parent stops the sweep
    supervise.adopt()                                 # a fork of marc's, not a stray copy
    if not die_with_parent(parent):                   # pragma: no cover - not Linux
        def watch() -> None:
            while os.getppid() == parent:
                threading.Event().wait(0.5)
            os._exit(1)
        threading.Thread(target=watch, daemon=True).start()


@contextlib.contextmanager
def sigint_blocked(block: bool = True, spawns: bool = True) -> Iterator[None]:
    """Block SIGINT in this thread while worker processes start.

    Processes started meanwhile, and threads that start them later (Dask's event loop),
    inherit the blocked signal, so the terminal's Ctrl-C, sent to the whole process group,
    reaches only this process (no traceback from every worker); a Ctrl-C that comes
    meanwhile is delivered when the block ends, not lost.

    Parameters
    ----------
    block : bool
        False does nothing.
    spawns : bool
        The workers are started by spawn, not fork: start multiprocessing's resource
        tracker first, as starting it unblocks SIGINT.
    """
    if not block or not hasattr(signal, "pthread_sigmask"):
        yield
        return
    if spawns:
        from multiprocessing import resource_tracker
        resource_tracker.ensure_running()
    old = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, old)


START_METHOD = "fork" if sys.platform.startswith("linux") else None
"""Start method of the local workers: fork on Linux, where a worker starts without
importing marc again (spawn and forkserver do); the pool starts before the progress bar, so no
thread of marc's is forked. The platform's default elsewhere."""


class LocalPool:
    """A process pool whose workers die with the sweep and are killed when it stops.

    Parameters
    ----------
    workers : int
        Worker processes.
    """

    def __init__(self, workers: int) -> None:
        from concurrent.futures import ProcessPoolExecutor
        context = multiprocessing.get_context(START_METHOD)
        self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=context,
                                        initializer=_worker_init, initargs=(os.getpid(),))

    def submit(self, point: Point) -> Any:
        """Run a point on a worker.

        Parameters
        ----------
        point : Point
            The point.

        Returns
        -------
        concurrent.futures.Future
            Of its rows.
        """
        return self.pool.submit(run_point, point)

    def as_completed(self, futures: dict) -> Iterable[Any]:
        """The futures as they finish.

        Parameters
        ----------
        futures : dict
            Future -> its point.

        Returns
        -------
        iterable of Future
        """
        from concurrent.futures import as_completed
        return as_completed(futures)

    def close(self, abort: bool) -> None:
        """Stop the workers: after the last point, or at once (killing them) on ``abort``.

        Parameters
        ----------
        abort : bool
            Whether the sweep stopped early (Ctrl-C, an error).
        """
        if not abort:
            self.pool.shutdown(wait=True)
            return
        # the running points cannot be cancelled: kill the workers so the process can exit
        kill = getattr(self.pool, "kill_workers", None)          # Python >= 3.14
        if kill is not None:
            kill()
        else:
            for process in list((getattr(self.pool, "_processes", None) or {}).values()):
                process.kill()
        self.pool.shutdown(wait=False, cancel_futures=True)


def _connect(client_class: type, address: str, timeout: float) -> Any:
    """``Client(address)`` with a deadline that also covers a server that accepts the TCP
    connection and never answers (Dask's own timeout waits for it forever): the client is
    made in a daemon thread, abandoned after ``timeout`` + 2 s."""
    import threading
    made: dict[str, Any] = {}

    def target() -> None:
        try:
            made["client"] = client_class(address, timeout=timeout)
        except BaseException as exc:              # noqa: BLE001 - handed to the caller
            made["error"] = exc

    thread = threading.Thread(target=target, name="marc-dask-connect", daemon=True)
    thread.start()
    thread.join(timeout + 2.0)
    if "error" in made:
        raise made["error"]
    if "client" not in made:
        raise TimeoutError(f"no answer from {address}")
    return made["client"]


class DaskPool:
    """A Dask client, on a LocalCluster (``"local"``) or a scheduler's address.

    Parameters
    ----------
    address : str
        ``"local"`` or the scheduler's address (``tcp://host:8786``).
    workers : int
        Workers of a LocalCluster.
    timeout : float
        How long to wait for the scheduler [s].

    Raises
    ------
    SweepExecutorError
        If no scheduler answers, or the address is not one.
    """

    def __init__(self, address: str, workers: int, timeout: float) -> None:
        import logging

        import dask
        from dask.distributed import Client, LocalCluster
        self.cluster = None
        try:
            if address == "local":
                # no dashboard, and the scheduler's own HTTP server (which dashboard=None
                # still starts, on 0.0.0.0:8787) on a free loopback port: two sweeps at
                # once do not collide, and nothing listens beyond this machine; and no
                # statistical profiler in the workers, which nothing here shows and which
                # samples the running point's stack every 10 ms under its loop's GIL
                with dask.config.set({"distributed.worker.profile.enabled": False}):
                    self.cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                                processes=True, dashboard_address=None,
                                                scheduler_kwargs={"dashboard_address":
                                                                  "127.0.0.1:0"},
                                                silence_logs=logging.CRITICAL)
                self.client = Client(self.cluster, timeout=timeout)
            else:
                self.client = _connect(Client, address, timeout)
        except Exception as exc:                      # noqa: BLE001 - reported in one line
            if self.cluster is not None:
                self.cluster.close()
            cause = failure_text(exc)
            if isinstance(exc, (OSError, TimeoutError)):
                cause = f"no Dask scheduler answered within {timeout:g} s ({cause})"
            elif address != "local" and (not isinstance(exc, ValueError)
                                         or "dimension" in str(exc)):
                # a length read from bytes that are not Dask's frames (EiB, or too many
                # axes), or a message that does not decode
                cause = (f"the server answered with bytes that are not Dask's protocol "
                         f"({' '.join(str(exc).split())[:120]}); expected a Dask scheduler "
                         f"(dask scheduler prints its address)")
            elif isinstance(exc, ValueError):
                cause = f"not a Dask scheduler address ({' '.join(str(exc).split())})"
            raise SweepExecutorError(f"--dask {address}: {cause}") from None
        self.futures: list = []

    def submit(self, point: Point) -> Any:
        """Run a point on a Dask worker.

        Parameters
        ----------
        point : Point
            The point.

        Returns
        -------
        dask.distributed.Future
            Of its rows.
        """
        future = self.client.submit(run_point, point, pure=False)
        self.futures.append(future)
        return future

    def as_completed(self, futures: dict) -> Iterable[Any]:
        """The futures as they finish.

        Parameters
        ----------
        futures : dict
            Future -> its point.

        Returns
        -------
        iterable of Future
        """
        from dask.distributed import as_completed
        return as_completed(futures)

    def close(self, abort: bool) -> None:
        """Close the client (and a LocalCluster); on ``abort`` kill the running tasks.

        Parameters
        ----------
        abort : bool
            Whether the sweep stopped early (Ctrl-C, an error).
        """
        if abort and self.cluster is not None:
            # a running task cannot be cancelled, and a graceful close waits for it: tell
            # our own cluster's nannies not to restart their workers, then kill those
            for nanny in list(self.cluster.workers.values()):
                pid = getattr(nanny, "pid", None)
                if hasattr(nanny, "close_gracefully") and pid:
                    nanny.close_gracefully(reason="marc sweep interrupted")
                    with contextlib.suppress(OSError):
                        os.kill(pid, signal.SIGKILL)
        elif abort:                                   # someone else's scheduler
            self.client.cancel(self.futures, force=True)
        timeout = 1 if abort else None
        with contextlib.ExitStack() as stack:
            if abort:                                 # the comms to the killed workers break
                stack.enter_context(_quiet("distributed"))
            with contextlib.suppress(TimeoutError, OSError):
                self.client.close(timeout=timeout)
            if self.cluster is not None:
                with contextlib.suppress(TimeoutError, OSError):
                    self.cluster.close(timeout=timeout)


@contextlib.contextmanager
def _quiet(name: str) -> Iterator[None]:
    """Only critical messages from the logger ``name`` meanwhile."""
    import logging
    logger = logging.getLogger(name)
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        logger.setLevel(level)
