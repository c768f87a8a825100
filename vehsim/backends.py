"""Where the runs of a sweep execute: processes on this machine (``local``) or Ray tasks on
this machine or a cluster (``ray``).

Both backends run the same function on each :class:`Task` (:func:`run_task`: load the point's
scenario, run it into its run directory, return its summary row) and hand every row to the
caller as it arrives, so the rows and run directories are the same whichever backend and
``jobs`` (apart from the wall-clock columns: ``real_time_factor``, ``ecu_*`` compute times).
A point that fails is a failed row with its cause, never an error of the sweep: a value the
scenario rejects, a run that diverges or whose plug-in raises, and a worker process that
dies while running it (killed, out of memory, a crash in native code).

**Warm workers.** A fresh process pays once for the imports, for loading numba's compiled
kernels from the on-disk cache (:mod:`vehsim.jitcache`; compiling them, about 30 s, after
vehsim changed) and for the plug-ins' first calls: 3-5 s, several 10 s double lane changes.
:func:`warm_up` runs the sweep's first grid point (values the user chose and the driver
validated, no sampled ones) for :data:`WARMUP_DURATION` without outputs, once per process:
with the local backend in this process first (a cold cache is compiled once, not in every
worker, and a worker forked from it inherits the loaded kernels), then in each worker before
its first point. Its results are dropped; it changes no run's results (every run builds its
own plant, sensors and plug-ins from its scenario and seed).

``local``: ``jobs = 1`` runs the points in this process; more start ``jobs`` worker processes
(forked where the system has fork) that live for the whole sweep, each with its own pipe. A
worker is given one point at a time: a round trip costs well under a millisecond against
about a second per run, so batching points would only coarsen the load balance. A worker
that dies is seen at once (its process sentinel): its point is a failed row with the exit
status, a fresh worker takes its place, the others go on. (A ``ProcessPoolExecutor`` cannot
say which point killed its worker, and on a broken pool it sends SIGTERM to the other
workers, whose runs defer it and then block on returning their result: the sweep hangs.)
A run interrupted by SIGINT / SIGTERM stops the sweep, as in one process.

``ray``: the points are Ray tasks (1 CPU each, no retries: a deterministic crash would only
crash again), at most ``jobs`` at a time. The session: ``ray_address`` (``--ray-address``),
else the ``RAY_ADDRESS`` environment variable, else a new local Ray on this machine with
``jobs`` CPUs, stopped at the end; a session already open in this process (``ray.init`` in a
script) is used as it is. Ray is imported only here. Workers write the run directories
themselves, in the driver's working directory, so ``--out`` and the scenario must be on a
filesystem that every node mounts at the same path (on one machine they are); ok runs whose
``metrics.json`` the driver cannot see get a warning. Every node needs the same vehsim (and
plug-in modules) installed.
"""

from __future__ import annotations

import contextlib
import copy
import itertools
import logging
import multiprocessing
import os
import signal
import socket
import sys
import threading
import warnings
from collections.abc import Callable
from dataclasses import dataclass, field
from multiprocessing.connection import wait
from pathlib import Path
from typing import Any

from vehsim.errors import ConfigError
from vehsim.interrupt import RunInterrupted

BACKENDS = ("local", "ray")
MAX_JOBS = 256            # parallel processes or concurrent Ray tasks
WARMUP_DURATION = 0.1     # s simulated by a warm-up run: 10 ECU ticks at 100 Hz
STOP_TIMEOUT = 30.0       # s a worker gets to end its run and exit when the sweep stops
CONNECT_TIMEOUT = 5.0     # s to reach a Ray cluster's address before the sweep starts
RAY_INSTALL = 'pip install "vehsim[ray]"'
DIED = "worker process died while running this point (killed, out of memory, or a crash in native code)"

Row = dict[str, Any]
OnRow = Callable[[int, Row], None]


@dataclass(frozen=True)
class Task:
    """One point of a sweep: ``index`` (its row), the scenario file, the point's values (its
    columns of the summary), the run directory and the sweep's fixed overrides."""

    index: int
    scenario: str
    point: dict[str, Any]
    out: str
    fixed: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class BackendOptions:
    """``kind``: :data:`BACKENDS`; ``jobs``: parallel processes (local) or concurrent tasks
    (ray), 1 to :data:`MAX_JOBS`; ``ray_address``: the Ray cluster (``--ray-address``)."""

    kind: str = "local"
    jobs: int = 1
    ray_address: str | None = None

    def __post_init__(self):
        if self.kind not in BACKENDS:
            raise ConfigError("vehsim sweep", "--backend", self.kind, "allowed: " + ", ".join(BACKENDS))
        if isinstance(self.jobs, bool) or not isinstance(self.jobs, int) or not 1 <= self.jobs <= MAX_JOBS:
            raise ConfigError("vehsim sweep", "--jobs", self.jobs,
                              f"allowed [1, {MAX_JOBS}] (parallel processes, or concurrent Ray tasks)")
        if self.ray_address is not None and self.kind != "ray":
            raise ConfigError("vehsim sweep", "--ray-address", self.ray_address, "only with --backend ray")

    def check(self) -> None:
        """Fail now, before anything runs, if the backend cannot be used: Ray not installed,
        or nothing answers at the cluster's address (Ray itself would retry for minutes)."""
        if self.kind != "ray":
            return
        import_ray()
        flag, address = self.ray_target()
        error = _unreachable(address)
        if error:
            raise ConfigError("vehsim sweep", flag, address,
                              f"no Ray cluster answers there ({error}); start its head with "
                              "`ray start --head`, or give neither for a local Ray")

    def ray_target(self) -> tuple[str, str]:
        """(where it was given, the address): ``--ray-address``, else ``RAY_ADDRESS``, else
        ``"local"`` (a new Ray on this machine)."""
        if self.ray_address:
            return "--ray-address", self.ray_address
        return "RAY_ADDRESS", os.environ.get("RAY_ADDRESS") or "local"


def _unreachable(address: str) -> str | None:
    """Why nothing accepts a connection at a ``HOST:PORT`` (or ``ray://HOST:PORT``) address;
    None if something does, or for ``auto`` / ``local``, which Ray resolves itself."""
    host, sep, port = address.removeprefix("ray://").rpartition(":")
    if not sep or not port.isdigit():
        return None
    try:
        socket.create_connection((host, int(port)), timeout=CONNECT_TIMEOUT).close()
    except OSError as exc:
        return str(exc) or type(exc).__name__
    return None


def import_ray():
    """The ``ray`` module, or a ConfigError saying how to install it."""
    try:
        import ray
    except ImportError:
        raise ConfigError("vehsim sweep", "--backend", "ray",
                          f"Ray is not installed: {RAY_INSTALL} (or --backend local)") from None
    return ray


# ---- in a worker ------------------------------------------------------------------------------
def overrides(task: Task) -> dict[str, Any]:
    """The point's overrides on top of the fixed ones, copied: loading a scenario sets dotted
    keys inside a table value (``road.friction.base`` into a ``--set road={...}``) in place."""
    return copy.deepcopy(task.fixed | task.point)


def run_task(task: Task) -> Row:
    """Run one point; its summary row: the point's values, status, failure, metrics and
    ``real_time_factor`` (without ``run_dir``: the caller adds it)."""
    from vehsim.api import run
    from vehsim.scenario import load_scenario

    row: Row = dict(task.point)
    try:
        res = run(load_scenario(task.scenario, overrides(task)), task.out)
        row["status"] = res.status
        row["failure"] = res.failure["cause"] if res.failure else ""
        for key, metric in res.metrics["metrics"].items():
            row[f"{key} [{metric['unit']}]"] = metric["value"]
        row["real_time_factor"] = res.metrics["real_time_factor"]["value"]
    except Exception as exc:  # a failed point is recorded; the sweep goes on
        row["status"] = "failed"
        row["failure"] = f"{type(exc).__name__}: {exc}"
    return row


def failed_row(task: Task, cause: str) -> Row:
    return dict(task.point) | {"status": "failed", "failure": cause}


_warm: set[str] = set()   # scenario files this process has warmed up with


def warm_up(task: Task) -> None:
    """Once per process and scenario file: run ``task``'s point for :data:`WARMUP_DURATION`
    without outputs (imports, kernels, plug-ins' first calls). Best effort: a point that fails
    here fails again, with its cause, when it really runs."""
    if task.scenario in _warm:
        return
    _warm.add(task.scenario)
    from vehsim.api import run
    from vehsim.scenario import load_scenario

    short = {"duration": WARMUP_DURATION, "output.parquet": False, "output.rrd": False}
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            run(load_scenario(task.scenario, overrides(task) | short), None, record="memory")
    except Exception:  # noqa: BLE001 (see above)
        pass


def _worker_main(conn, warm: Task, inherited=()) -> None:
    """A local worker: warm up, then run the tasks it is sent until None (or the pipe closes).
    ``inherited``: the driver's ends of the other workers' pipes, which a fork copied (closed
    here, so that each pipe ends when the driver does)."""
    for other in inherited:
        other.close()
    try:
        warm_up(warm)
        while (task := conn.recv()) is not None:
            try:
                reply = ("row", run_task(task))
            except BaseException as exc:   # RunInterrupted (SIGINT / SIGTERM): the sweep stops
                conn.send(("raise", _portable(exc)))
                return
            conn.send(reply)
    except (EOFError, OSError, KeyboardInterrupt):   # the driver is gone, or Ctrl-C while idle
        return


def _portable(exc: BaseException) -> BaseException:
    """``exc`` without what it carries: a RunInterrupted holds its run's whole record."""
    if isinstance(exc, RunInterrupted):
        return RunInterrupted(exc.signum)
    return exc if isinstance(exc, (KeyboardInterrupt, SystemExit)) else RuntimeError(f"{type(exc).__name__}: {exc}")


def _ray_task(task: Task, warm: Task, cwd: str) -> Row:
    if os.getcwd() != cwd:    # relative paths as the driver gave them (a shared filesystem)
        os.chdir(cwd)
    warm_up(warm)
    return run_task(task)


# ---- in the driver ----------------------------------------------------------------------------
def run_tasks(tasks: list[Task], options: BackendOptions, on_row: OnRow, warm: Task | None = None) -> None:
    """Run every task on the backend; ``on_row(index, row)`` for each, as they finish.
    ``warm``: the point every process warms up with (default the first task's)."""
    if not tasks:
        return
    warm = warm or tasks[0]
    if options.kind == "ray":
        _run_ray(tasks, options, on_row, warm)
        return
    with _sigterm_raises():
        warm_up(warm)
        if options.jobs == 1:
            for task in tasks:
                on_row(task.index, run_task(task))
        else:
            _run_local(tasks, options.jobs, on_row, warm)


@contextlib.contextmanager
def _sigterm_raises():
    """SIGTERM to the driver between runs raises RunInterrupted, as SIGINT raises
    KeyboardInterrupt: the sweep stops its workers and writes the rows it has (Python's
    default would end the process at once). Inside a run, the run's own guard defers it."""
    if threading.current_thread() is not threading.main_thread() \
            or signal.getsignal(signal.SIGTERM) is signal.SIG_IGN:   # nohup: keep it ignored
        yield
        return

    def interrupted(signum, frame):
        raise RunInterrupted(signum)

    previous = signal.signal(signal.SIGTERM, interrupted)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous if previous is not None else signal.SIG_DFL)


class _Worker:
    """A worker process, its end of the pipe and the task it runs (None: idle)."""

    def __init__(self, context, warm: Task, others: list[_Worker]):
        self.conn, child = context.Pipe()
        inherited = tuple(w.conn for w in others) if context.get_start_method() == "fork" else ()
        self.process = context.Process(target=_worker_main, args=(child, warm, inherited),
                                       name="vehsim-sweep-worker")
        self.process.start()
        child.close()
        self.task: Task | None = None

    def give(self, task: Task | None) -> None:
        """Send it ``task`` (None: exit)."""
        self.task = task
        try:
            self.conn.send(task)
        except OSError:   # it has died: its sentinel says so
            pass

    def stop(self) -> None:
        """Let it end its run and exit; SIGTERM if it still runs one, SIGKILL after
        :data:`STOP_TIMEOUT`."""
        if self.task is None:
            self.give(None)
        elif self.process.is_alive():
            os.kill(self.process.pid, signal.SIGTERM)   # its run ends as failed at the next ECU tick
        self.process.join(STOP_TIMEOUT)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()


def _run_local(tasks: list[Task], jobs: int, on_row: OnRow, warm: Task) -> None:
    # fork where there is one: a worker starts with this process's imports and loaded kernels
    context = multiprocessing.get_context("fork" if sys.platform == "linux" else None)
    queue = iter(tasks)
    workers: list[_Worker] = []
    try:
        for task in itertools.islice(queue, jobs):
            workers.append(_Worker(context, warm, workers))
            workers[-1].give(task)
        while busy := [w for w in workers if w.task is not None]:
            ready = set(wait([w.conn for w in busy] + [w.process.sentinel for w in busy]))
            for w in (w for w in busy if w.conn in ready or w.process.sentinel in ready):
                task, reply = w.task, _reply(w)
                if reply is None:      # it died: the point fails, a fresh worker takes the next
                    on_row(task.index, failed_row(task, f"{DIED} ({_exit_status(w.process)})"))
                    w.task = None
                    w.stop()
                    workers.remove(w)
                    if (task := next(queue, None)) is not None:
                        workers.append(_Worker(context, warm, workers))
                        workers[-1].give(task)
                    continue
                if reply[0] == "raise":
                    w.task = None
                    raise reply[1]
                on_row(task.index, reply[1])
                w.give(next(queue, None))
    finally:
        for w in workers:
            w.stop()


def _reply(worker: _Worker):
    """What ``worker`` sent for its task, or None if it died without sending it."""
    try:
        return worker.conn.recv() if worker.conn.poll() else None
    except (EOFError, OSError):
        return None


def _exit_status(process) -> str:
    process.join(1.0)
    code = process.exitcode
    if code is not None and code < 0:
        return f"signal {signal.Signals(-code).name}"
    return f"exit code {code}"


def _run_ray(tasks: list[Task], options: BackendOptions, on_row: OnRow, warm: Task) -> None:
    ray = import_ray()
    own = start_ray(options)
    running: dict[Any, Task] = {}
    try:
        remote = ray.remote(num_cpus=1, max_retries=0)(_ray_task)
        cwd, queue, unseen = os.getcwd(), iter(tasks), 0
        while True:
            for task in itertools.islice(queue, options.jobs - len(running)):
                running[remote.remote(task, warm, cwd)] = task
            if not running:
                break
            ready, _ = ray.wait(list(running), num_returns=1)
            for ref in ready:
                task = running.pop(ref)
                try:
                    row = ray.get(ref)
                except Exception as exc:  # noqa: BLE001 (a task that raised, or whose worker died)
                    row = failed_row(task, _ray_cause(ray, exc))
                unseen += row["status"] == "ok" and not (Path(task.out) / "metrics.json").is_file()
                on_row(task.index, row)
        if unseen:
            warnings.warn(f"{unseen} ok runs are not in --out as this machine sees it: Ray workers on "
                          "other nodes wrote them; --out must be on a filesystem every node mounts at "
                          "the same path (their rows are in the summary)", RuntimeWarning, stacklevel=3)
    except BaseException:
        for ref in running:   # Ctrl-C, or an error of the driver: stop what still runs
            ray.cancel(ref, force=True)
        raise
    finally:
        if own:
            ray.shutdown()


def _ray_cause(ray, exc: Exception) -> str:
    if isinstance(exc, (ray.exceptions.WorkerCrashedError, ray.exceptions.NodeDiedError)):
        return f"{DIED} ({type(exc).__name__})"
    cause = getattr(exc, "cause", None) or exc     # RayTaskError: what the task raised
    text = str(cause).strip().splitlines()
    return f"{type(cause).__name__}: {text[-1] if text else ''}"


def start_ray(options: BackendOptions) -> bool:
    """Open the Ray session the sweep runs on (module notes); False if one was already open
    in this process (it is then left open)."""
    ray = import_ray()
    if ray.is_initialized():
        return False
    flag, address = options.ray_target()
    kwargs: dict[str, Any] = {}
    if address == "local":
        kwargs = {"num_cpus": options.jobs, "include_dashboard": False}
        extra = _user_paths()
        if extra:   # plug-in modules the driver imports from its sys.path (a script's, pytest's)
            kwargs["runtime_env"] = {"env_vars": {"PYTHONPATH": os.pathsep.join(extra + ["${PYTHONPATH}"])}}
    try:
        ray.init(address=address, logging_level=logging.WARNING, **kwargs)
    except (ConnectionError, ValueError, RuntimeError) as exc:
        raise ConfigError("vehsim sweep", flag, address,
                          f"cannot connect to a Ray cluster there ({exc}); start one with "
                          "`ray start --head`, or give neither for a local Ray") from None
    return True


def _user_paths() -> list[str]:
    """Directories on this process's sys.path that a local Ray worker would not have: not the
    interpreter's, not the current directory, not on PYTHONPATH."""
    inherited = {os.path.abspath(p) for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p}
    inherited.add(os.getcwd())
    prefixes = tuple({sys.prefix, sys.base_prefix, sys.exec_prefix})
    out = []
    for p in sys.path:
        p = os.path.abspath(p) if p else os.getcwd()
        if os.path.isdir(p) and p not in inherited and not p.startswith(prefixes) and p not in out:
            out.append(p)
    return out
