"""Where runs execute: the seam between the runner's scheduling and the processes that train.

A backend takes a function and its arguments and returns a handle with ``done()`` and ``result()`` (a
:class:`concurrent.futures.Future` here; a cluster executor's job handle has the same two methods), and hands the
progress reports that runs send through :func:`report_progress` to the listener the runner gives it
(:meth:`Backend.listen`). Three backends exist:

- :class:`InProcessBackend`: runs each call at once, in this process; its reports reach the listener as they are
  made, so the progress bar moves during the run;
- :class:`LocalProcessBackend`: a pool of spawned worker processes that die with the process that started them,
  however it dies (``SIGKILL`` included): on Linux the kernel kills them (``PR_SET_PDEATHSIG``), and everywhere
  a thread in each worker watches the parent's pid. Progress comes back through a ``multiprocessing`` queue
  handed to the workers when they start (no ``Manager`` server process, which would outlive a killed parent).
- :class:`SubmititBackend`: each call is a `submitit <https://github.com/facebookincubator/submitit>`_ job:
  SLURM on a cluster, submitit's local executor (subprocesses) or its debug executor (this process) elsewhere.
  Jobs outlive the command (a cluster's queue holds them); the run folder's lock and commit make that safe: a
  command started again waits for the runs still held by jobs instead of training them twice. Their reports
  cannot reach the command (``reports_progress`` is false): the runner reads their attempts' progress files.
"""

import contextlib
import ctypes
import ctypes.util
import multiprocessing
import os
import queue
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import Future, ProcessPoolExecutor
from typing import Any, Protocol

from a2d_envs.optional import require

#: Where :func:`report_progress` sends ``(run folder, new interactions)`` in this process (set by the backend)
_progress_sink: Any | None = None
#: ``prctl`` option that makes the kernel send a signal when the parent dies (``linux/prctl.h``)
PR_SET_PDEATHSIG = 1
#: Seconds between two looks of the watchdog thread at the parent's pid
WATCHDOG_PERIOD = 0.5
#: What needs submitit, for the error that names the ``experiments`` extra where it is missing
SUBMITIT_PURPOSE = "--backend submitit"


def report_progress(folder: str, interactions: int) -> None:
    """Tell the command that ``interactions`` more interactions of the run in ``folder`` are done (for its
    progress bar); does nothing where no backend listens."""
    if _progress_sink is not None:
        _progress_sink.put((folder, interactions))


class Handle(Protocol):
    """What :meth:`Backend.submit` returns: a :class:`concurrent.futures.Future` or a cluster job."""

    def done(self) -> bool: ...

    def result(self) -> Any: ...


#: Takes a progress report: ``(run folder, new interactions)``
Listener = Callable[[str, int], None]


class Backend(Protocol):
    """Executes the runner's calls.

    :param workers: Calls that may run at once
    :param reports_progress: Whether the calls' progress reports reach the listener (in this process and from
        local workers they do; from submitit's jobs they do not)
    """

    workers: int
    reports_progress: bool

    def submit(self, function: Callable[..., Any], *args: Any) -> Handle:
        """Start ``function(*args)`` (a module-level function: workers import it) and return its handle."""
        ...

    def listen(self, listener: Listener) -> None:
        """Hand every progress report of the calls to ``listener``: as it is made, for calls in this process; at
        each :meth:`poll`, for calls in worker processes."""
        ...

    def poll(self) -> None:
        """Hand the reports that came from worker processes since the last call to the listener."""
        ...

    def close(self, cancel: bool = False) -> None:
        """Release the workers; with ``cancel``, stop the calls still running."""
        ...


def _drain(source: Any) -> list[tuple[str, int]]:
    reports = []
    try:
        while True:
            reports.append(source.get_nowait())
    except queue.Empty:
        pass
    except (OSError, EOFError, ValueError):  # the queue was closed under a dead pool
        pass
    return reports


def _ignore(folder: str, interactions: int) -> None:
    """The listener of a backend that nobody listens to."""


class _Relay:
    """The progress sink of runs in this process: each report goes to the listener at once."""

    def __init__(self) -> None:
        self.listener: Listener = _ignore

    def put(self, report: tuple[str, int]) -> None:
        self.listener(*report)


class InProcessBackend:
    """Runs every call in this process, one after the other (``--workers 1``); the calls' progress reports reach
    the listener as they are made."""

    workers = 1
    reports_progress = True

    def __init__(self) -> None:
        global _progress_sink
        self._relay = _Relay()
        _progress_sink = self._relay

    def submit(self, function: Callable[..., Any], *args: Any) -> Future:
        future: Future = Future()
        try:
            future.set_result(function(*args))
        except Exception as error:
            future.set_exception(error)
        return future

    def listen(self, listener: Listener) -> None:
        self._relay.listener = listener

    def poll(self) -> None:
        pass  # the reports went to the listener as they were made

    def close(self, cancel: bool = False) -> None:
        global _progress_sink
        _progress_sink = None


def die_with_parent(parent_pid: int) -> None:
    """Make this process die as soon as the process ``parent_pid`` (its parent) does.

    On Linux the kernel sends ``SIGKILL`` when the parent exits (``prctl(PR_SET_PDEATHSIG)``); a daemon thread
    that compares the parent's pid with ``parent_pid`` every :data:`WATCHDOG_PERIOD` seconds covers the other
    systems (and a parent that died before the ``prctl`` call).

    :param parent_pid: The pid of the process that started this one
    """
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(ctypes.util.find_library("c") or None, use_errno=True)
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass  # the watchdog below still applies
    if os.getppid() != parent_pid:
        os._exit(1)

    def watch() -> None:
        while True:
            if os.getppid() != parent_pid:
                os.kill(os.getpid(), signal.SIGKILL)
            time.sleep(WATCHDOG_PERIOD)

    threading.Thread(target=watch, name="die-with-parent", daemon=True).start()


def _initialize_worker(progress_queue: Any, parent_pid: int) -> None:
    """Pool initializer: die with the parent, report progress through ``progress_queue``."""
    global _progress_sink
    die_with_parent(parent_pid)
    _progress_sink = progress_queue


class LocalProcessBackend:
    """A pool of ``workers`` spawned processes on this machine, which die with this process.

    submitit's local executor is not used here: its jobs are processes that outlive a killed command and report
    only through files, where these workers die with the command on any kill (``kill -9`` included) and send their
    progress through a queue.

    :param workers: Number of worker processes
    """

    reports_progress = True

    def __init__(self, workers: int) -> None:
        self.workers = workers
        self._listener: Listener = _ignore
        context = multiprocessing.get_context("spawn")
        self._queue = context.Queue()
        self._pool = ProcessPoolExecutor(
            workers, mp_context=context, initializer=_initialize_worker, initargs=(self._queue, os.getpid())
        )

    def submit(self, function: Callable[..., Any], *args: Any) -> Future:
        return self._pool.submit(function, *args)

    def listen(self, listener: Listener) -> None:
        self._listener = listener

    def poll(self) -> None:
        for report in _drain(self._queue):
            self._listener(*report)

    def close(self, cancel: bool = False) -> None:
        if cancel:
            # Runs in progress stop now (their attempts are redone by the next command); shutdown alone would
            # wait for them
            processes = list(getattr(self._pool, "_processes", {}).values())
            self._pool.shutdown(wait=False, cancel_futures=True)
            for process in processes:
                if process.is_alive():
                    process.kill()
            for process in processes:
                process.join(timeout=5)
        else:
            self._pool.shutdown(wait=True)
        self._queue.close()
        self._queue.join_thread()


@contextlib.contextmanager
def _sigint_not_ignored() -> Iterator[None]:
    """Processes started inside do not inherit an ignored ``SIGINT``.

    submitit cancels a local job with ``SIGINT``, and an ignored disposition survives ``exec``: a command started
    with ``&`` from a script (a POSIX shell ignores ``SIGINT`` there) would start jobs that nothing can cancel. A
    handled signal is reset to its default in the new process, so for the time of the block this one handles it,
    by doing nothing (it still ignores it in effect); its own disposition is restored after.
    """
    ignored = (
        threading.current_thread() is threading.main_thread() and signal.getsignal(signal.SIGINT) is signal.SIG_IGN
    )
    if ignored:
        signal.signal(signal.SIGINT, lambda signum, frame: None)
    try:
        yield
    finally:
        if ignored:
            signal.signal(signal.SIGINT, signal.SIG_IGN)


class SubmititBackend:
    """Every call a submitit job, at most ``workers`` queued or running at once.

    The results root must be on a filesystem the jobs share with the command (a cluster's shared home or scratch):
    runs lock and commit their folders there as on one machine, so resumability and provenance are the same.

    :param folder: Where submitit keeps its job files (pickled calls, logs, results); on the shared filesystem
    :param workers: Jobs at once
    :param cluster: ``None`` (SLURM where ``sbatch`` exists, else local), ``"slurm"``, ``"local"`` (subprocesses
        on this machine) or ``"debug"`` (in this process, for tests)
    :param parameters: submitit's executor parameters, e.g. ``timeout_min``, ``cpus_per_task``, ``gpus_per_node``,
        ``mem_gb``, ``slurm_partition``, ``slurm_additional_parameters``
    """

    #: A job's reports stay in its process (on another machine, on SLURM): the runner follows its progress file
    reports_progress = False

    def __init__(self, folder: str | os.PathLike, workers: int, cluster: str | None = None, **parameters: Any):
        submitit = require("submitit", "experiments", SUBMITIT_PURPOSE)
        self.workers = workers
        self.executor = submitit.AutoExecutor(folder=folder, cluster=cluster)
        # One torch thread per run, as the local workers have (see a2d_experiments.training.train)
        self.executor.update_parameters(**{"cpus_per_task": 1, "timeout_min": 24 * 60, **parameters})
        self._jobs: list[Any] = []

    def submit(self, function: Callable[..., Any], *args: Any) -> Any:
        with _sigint_not_ignored():
            job = self.executor.submit(function, *args)
        self._jobs.append(job)
        return job

    def listen(self, listener: Listener) -> None:
        pass  # no report reaches this process

    def poll(self) -> None:
        pass

    def close(self, cancel: bool = False) -> None:
        if cancel:
            # Jobs of a cut-short command stop (their attempts are redone by the next command)
            for job in self._jobs:
                if not job.done():
                    job.cancel(check=False)
        self._jobs = []


def make_backend(
    workers: int, backend: str = "local", folder: str | os.PathLike | None = None, **parameters: Any
) -> Backend:
    """The backend for the command line: ``local`` is this process for ``--workers 1`` and a local pool otherwise;
    ``submitit`` is :class:`SubmititBackend` with ``folder`` and ``parameters`` (its ``cluster`` among them)."""
    if backend == "submitit":
        if folder is None:
            raise ValueError("the submitit backend needs a folder for its job files (--submitit-folder)")
        return SubmititBackend(folder, workers, **parameters)
    if backend != "local":
        raise ValueError(f"unknown backend {backend!r}: local or submitit")
    return InProcessBackend() if workers == 1 else LocalProcessBackend(workers)
