"""Where the runs of ``compare``, ``sweep`` and ``tune`` execute: Dask distributed.

With no scheduler address, an embedded ``LocalCluster`` of ``workers`` processes (one
thread each) starts and stops with the :class:`Engine`. With ``scheduler``
(``tcp://host:port``), the runs go to an existing Dask cluster, whose workers must have
hpf_pin installed (the same version; see the README). A task is a function of this
package and its arguments; it returns a plain result, and catches its own errors.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import os
import re
import signal
import threading
import uuid
from typing import Any, Callable, Iterable, Iterator, Optional

from .errors import ConfigError

__all__ = ["Engine", "default_workers", "check_scheduler_address", "stop_check", "run_stoppable"]

_ADDRESS = re.compile(r"^(tcp|tls|inproc|ws|wss)://[^\s/]+(:\d{1,5})?$")
CONNECT_TIMEOUT = 20.0  # [s] to reach a scheduler and see a worker
PROBE_TIMEOUT = 5.0  # [s] to open a TCP connection to the scheduler's port
DEFAULT_PORT = 8786  # a Dask scheduler's


def default_workers() -> int:
    """The number of cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def check_scheduler_address(address: str) -> str:
    """``tcp://host:port`` (a bare ``host:port`` gets ``tcp://``); ConfigError otherwise."""
    text = address.strip()
    if "://" not in text:
        text = "tcp://" + text
    if not _ADDRESS.match(text):
        raise ConfigError(f"--scheduler: {address!r}: expected a Dask scheduler address such as tcp://10.0.0.5:8786")
    return text


async def _identity(address: str) -> str:
    """What answers Dask's ``identity`` at ``address`` ("Scheduler" for a scheduler), or why nothing does."""
    from distributed.comm import connect

    try:
        comm = await asyncio.wait_for(connect(address, timeout=PROBE_TIMEOUT), PROBE_TIMEOUT)
    except Exception as exc:  # noqa: BLE001  (a timeout, a refused or reset connection, a garbled handshake)
        return f"no Dask handshake in {PROBE_TIMEOUT:g} s" if isinstance(exc, TimeoutError) else type(exc).__name__
    try:
        await asyncio.wait_for(comm.write({"op": "identity"}), PROBE_TIMEOUT)
        reply = await asyncio.wait_for(comm.read(), PROBE_TIMEOUT)
    except Exception as exc:  # noqa: BLE001
        return f"no reply to Dask's identity ({type(exc).__name__})"
    finally:
        comm.abort()
    return str(reply.get("type")) if isinstance(reply, dict) else f"a reply of type {type(reply).__name__}"


WORKER_BYTES = 400 * 2**20  # memory of one worker process with hpf_pin, Pinocchio and numba loaded (~350 MB seen)


def check_local_workers(n: int, available: Optional[int] = None) -> None:
    """ConfigError if ``n`` embedded worker processes would take more than half the memory available now;
    a warning if they are more than the cores (the runs are CPU-bound: more gives no more throughput)."""
    import warnings

    from .errors import HpfPinWarning
    from .guards import MEMORY_SHARE, available_memory

    avail = available_memory() if available is None else available
    if avail is not None and n * WORKER_BYTES > MEMORY_SHARE * avail:
        raise ConfigError(f"--workers: {n}: {n} worker processes take about {n * WORKER_BYTES / 2**30:.3g} GB, more "
                          f"than {MEMORY_SHARE:.0%} of the {avail / 2**30:.3g} GB of memory available; at most "
                          f"{max(1, int(MEMORY_SHARE * avail // WORKER_BYTES))} here")
    cores = default_workers()
    if n > cores:
        warnings.warn(f"--workers {n} on {cores} cores: the runs are CPU-bound, so more workers than cores add no "
                      "throughput", HpfPinWarning, stacklevel=2)


def _hpf_pin_version() -> str:
    """Run on each worker: the hpf_pin it imports."""
    import hpf_pin

    return hpf_pin.__version__


@contextlib.contextmanager
def _workers_ignore_sigint() -> Iterator[None]:
    """While the embedded cluster's worker processes start, SIGINT is ignored, which they inherit: a terminal's
    Ctrl-C goes to the whole process group, and this process, not the workers, decides what it means."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def stop_check(name: Optional[str]):
    """On a worker: a callable saying whether the engine named ``name`` asked its runs to stop (None: never)."""
    if not name:
        return None
    try:
        from distributed import Event, get_client

        event = Event(name, client=get_client())
    except (ImportError, ValueError):  # not inside a Dask task (a run called directly)
        return None
    return lambda: bool(event.is_set())


def run_stoppable(sim, stop: Optional[str] = None):
    """``sim.run()`` in a task: its HpfPinWarnings kept in the result (the caller reports them), and the run
    ended as Ctrl-C would (its log so far kept) once the engine named ``stop`` asks (:meth:`Engine.stop`)."""
    import warnings

    from .errors import HpfPinWarning
    from .hooks import StopCheck

    check = stop_check(stop)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", HpfPinWarning)
        return sim.run(hooks=[StopCheck(check)] if check else ())


class Engine:
    """A Dask client on an embedded LocalCluster of ``workers`` processes, or on the cluster at ``scheduler``.

    Use it as a context manager; :meth:`map_unordered` runs tasks and yields their results as they finish.
    """

    def __init__(self, workers: Optional[int] = None, scheduler: Optional[str] = None):
        self.scheduler = check_scheduler_address(scheduler) if scheduler else None
        self.requested = workers
        self.cluster = None
        self.client = None
        self.stop_name = f"hpf-pin-stop-{uuid.uuid4().hex}"  # the Dask Event a task's runs poll (stop())

    # ----------------------------------------------------------- lifetime
    def __enter__(self) -> "Engine":
        try:
            self.start()
        except BaseException:  # Ctrl-C or an error after the cluster started: __exit__ will not run
            self.close()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def start(self) -> None:
        from distributed import Client, LocalCluster

        quiet = logging.ERROR
        for name in ("distributed", "distributed.worker", "distributed.scheduler", "distributed.nanny"):
            logging.getLogger(name).setLevel(quiet)
        if self.scheduler is None:
            n = self.requested or default_workers()
            check_local_workers(n)
            # no dashboard; the scheduler's HTTP routes on a free port (on 8787, the default, a second cluster
            # would warn that the port is taken)
            with _workers_ignore_sigint():  # Ctrl-C reaches the runs through stop(), not by killing the workers
                self.cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=None,
                                            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                                            silence_logs=quiet)
            self.client = Client(self.cluster, set_as_default=False)
            return
        self._probe()
        try:
            self.client = Client(self.scheduler, timeout=CONNECT_TIMEOUT, set_as_default=False)
        except Exception as exc:  # noqa: BLE001  (OSError, TimeoutError; MemoryError etc. from a non-Dask peer)
            raise ConfigError(f"--scheduler: {self.scheduler}: cannot reach a Dask scheduler there "
                              f"({str(exc).splitlines()[0] if str(exc) else type(exc).__name__}); start one with "
                              "`dask scheduler` (see the README)") from None
        try:
            self.client.wait_for_workers(1, timeout=CONNECT_TIMEOUT)
        except (OSError, TimeoutError):
            self.close()
            raise ConfigError(f"--scheduler: {self.scheduler}: the scheduler has no workers after "
                              f"{CONNECT_TIMEOUT:g} s; start some with `dask worker {self.scheduler}`") from None
        self._check_workers()

    def _probe(self) -> None:
        """A tcp:// address where nothing listens fails now (Dask's Client would retry for CONNECT_TIMEOUT)."""
        import socket

        scheme, _, rest = self.scheduler.partition("://")
        if scheme != "tcp":
            return
        host, sep, port = rest.rpartition(":")
        if not sep or not port.isdigit():
            host, port = rest, str(DEFAULT_PORT)
        try:
            socket.create_connection((host.strip("[]"), int(port)), timeout=PROBE_TIMEOUT).close()
        except OSError as exc:
            why = exc.strerror or str(exc) or type(exc).__name__
            raise ConfigError(f"--scheduler: {self.scheduler}: cannot reach a Dask scheduler there ({why}); start one "
                              "with `dask scheduler` (see the README)") from None
        # something listens; a peer that is not a Dask scheduler (its dashboard's port, a web server) would
        # hold Dask's Client in its handshake for good
        from concurrent.futures import ThreadPoolExecutor

        with ThreadPoolExecutor(1) as pool:  # a fresh event loop, whatever this thread runs
            kind = pool.submit(asyncio.run, _identity(self.scheduler)).result()
        if kind != "Scheduler":
            raise ConfigError(f"--scheduler: {self.scheduler}: no Dask scheduler answers there ({kind}); a scheduler "
                              f"listens on port {DEFAULT_PORT} unless told otherwise (its dashboard's port is "
                              "another)")

    def _check_workers(self) -> None:
        import hpf_pin

        try:
            found = self.client.run(_hpf_pin_version)
        except Exception as exc:  # a worker without hpf_pin fails to unpickle the function
            self.close()
            raise ConfigError(f"--scheduler: {self.scheduler}: a worker cannot import hpf_pin ({type(exc).__name__}: "
                              f"{exc}); install the package on every worker (see the README)") from None
        other = {w: v for w, v in found.items() if v != hpf_pin.__version__}
        if other:
            w, v = next(iter(other.items()))
            self.close()
            raise ConfigError(f"--scheduler: {self.scheduler}: worker {w} has hpf_pin {v}, this one "
                              f"{hpf_pin.__version__}; install the same version on every worker")

    def stop(self) -> None:
        """Ask every running task to end its run as Ctrl-C would (each keeps its log so far)."""
        from distributed import Event

        try:
            Event(self.stop_name, client=self.client).set()
        except Exception:  # noqa: BLE001  (the cluster already gone)
            pass

    def close(self) -> None:
        for thing in (self.client, self.cluster):
            if thing is not None:
                try:
                    thing.close()
                except Exception:  # noqa: BLE001  (closing after Ctrl-C may find it half gone)
                    pass
        self.client = self.cluster = None

    # ----------------------------------------------------------- running
    @property
    def workers(self) -> int:
        """Worker processes now connected."""
        return len(self.client.scheduler_info(n_workers=-1).get("workers", {})) if self.client else 0

    def describe(self) -> str:
        where = self.scheduler or "an embedded LocalCluster"
        return f"{self.workers} Dask workers on {where}"

    def submit(self, fn: Callable, *args: Any):
        """A future of ``fn(*args)`` (never cached: every call runs)."""
        return self.client.submit(fn, *args, pure=False)

    def as_completed(self, futures=()):
        """Dask's as_completed on this engine's client (``add`` more futures to it as they are made)."""
        from distributed import as_completed

        return as_completed(list(futures), loop=self.client.loop)

    def map_unordered(self, fn: Callable, items: Iterable, *args: Any) -> Iterator[tuple[int, Any]]:
        """(index, ``fn(item, *args)``) of each item, as they finish. Leaving early (Ctrl-C, ``break``)
        cancels what has not finished."""
        from distributed import as_completed

        futures = {}
        for i, item in enumerate(items):
            futures[self.submit(fn, item, *args)] = i
        pending = set(futures)
        try:
            for fut in as_completed(list(futures), loop=self.client.loop):
                pending.discard(fut)
                yield futures[fut], fut.result()
        finally:
            if pending:
                self.client.cancel(list(pending), force=True)
