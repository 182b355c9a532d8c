"""Run a sweep's cases on Dask (``dask.distributed``) and keep every finished row.

The engine is an existing one, so a sweep that outgrows a laptop moves to a cluster by
changing one argument:

* default: a :class:`~distributed.LocalCluster` on this machine, one single-threaded worker
  *process* per core (the kernels are single-threaded numba, so processes, not threads, give
  parallelism), scheduler and dashboard on 127.0.0.1;
* ``scheduler="tcp://host:8786"``: any running Dask scheduler (``dask scheduler`` and
  ``dask worker`` started by hand, dask-jobqueue on SLURM/PBS, dask-kubernetes, Coiled). The
  workers need drill_sim installed; the cases travel with their resolved config and schedule,
  so the workers need none of the spec's files. Bags (``keep_bags``) are written by the worker
  under ``OUT/bags/``: on a cluster, put ``OUT`` on a shared filesystem if you keep bags.

The client submits the pending cases a few more than there are worker threads at a time
(so a sweep of 100 000 cases does not sit in the scheduler at once, and the pool grows with
an adaptive cluster), collects them with ``as_completed``, and writes each row to
``OUT/cases/`` as it arrives (:mod:`.store`). A worker that dies is Dask's to handle: its
case is re-run on another worker, and only a case that kills ``allowed-failures`` (3) workers
comes back ``lost`` (retried by the next run). Ctrl-C or SIGTERM stops the sweep: pending
cases are cancelled, the table is rebuilt from what finished, and the same command resumes.
"""

from __future__ import annotations

import contextlib
import logging
import math
import random
import shutil
import sys
import time
import warnings
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from drill_sim.errors import DrillSimError
from drill_sim.shutdown import sigterm_as_interrupt
from drill_sim.stepping.warmup import warm_up

from .case import FINAL, LOST, OK, Case, run_case
from .spec import Sweep
from .store import Store

CONNECT_TIMEOUT = 30.0  # s to reach a scheduler given by address
DASHBOARD = "127.0.0.1:8787"  # local cluster's dashboard (another free port if taken)


class SweepError(DrillSimError):
    """The sweep engine cannot start (no scheduler at the address, no workers...)."""


@dataclass(frozen=True)
class SweepResult:
    out: Path
    table: Path
    total: int  # cases in the design
    done: int  # with a final row (ok, diverged or error) now
    failed: int  # diverged or error rows
    lost: int  # cases whose workers died each time (retried by the next run)
    ran: int  # cases run by this call
    skipped: int  # already done before this call
    interrupted: bool
    dashboard: str | None
    wall_time: float  # s


def default_workers() -> int:
    """One worker per core this process may use."""
    try:
        import os

        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        import os

        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def client(workers: int | None = None, scheduler: str | None = None) -> Iterator[Any]:
    """A Dask client: on a new local cluster of ``workers`` processes, or on ``scheduler``."""
    from distributed import Client, LocalCluster

    if scheduler is not None:
        try:
            c = Client(scheduler, timeout=f"{CONNECT_TIMEOUT}s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as err:
            raise SweepError(f"--scheduler {scheduler}: cannot connect ({' '.join(str(err).split()) or type(err).__name__})") from None
        try:
            yield c
        finally:
            c.close()
        return
    warm_up()  # the workers then load the kernels from numba's cache
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # "port 8787 is already in use": another is taken, the link says which
        cluster = LocalCluster(n_workers=workers or default_workers(), threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=DASHBOARD, silence_logs=logging.ERROR)
    try:
        c = Client(cluster, set_as_default=False)
        try:
            yield c
        finally:
            c.close()
    finally:
        cluster.close()


def dashboard_link(c: Any) -> str | None:
    """The scheduler's dashboard URL, or None if it serves none (bokeh missing, --no-dashboard)."""
    try:
        if "dashboard" not in c.scheduler_info().get("services", {}):
            return None
        return str(c.dashboard_link)
    except Exception:  # noqa: BLE001
        return None


def run(sweep: Sweep, out: str | Path, workers: int | None = None, scheduler: str | None = None,
        csv: bool = False, progress: bool = True, log: Callable[[str], None] | None = None) -> SweepResult:
    """Run every pending case of ``sweep`` into ``out`` (resuming what an earlier run left)."""
    log = log or (lambda text: print(text, file=sys.stderr, flush=True))
    start = time.perf_counter()
    store = Store(Path(out))
    store.out.mkdir(parents=True, exist_ok=True)
    copy = store.out / "spec.yaml"  # what was run, beside its results
    if not copy.exists() or not copy.samefile(sweep.path):
        shutil.copyfile(sweep.path, copy)
    cases = sweep.cases(store.bag_dir)
    pending = store.pending(cases, sweep.spec.keep_bags)
    skipped = len(cases) - len(pending)
    ran = 0
    interrupted = False
    link = None
    if pending:
        if skipped:
            log(f"sweep: {skipped} of {len(cases)} cases already done in {store.out}; running the other {len(pending)}")
        try:
            with client(workers, scheduler) as c, sigterm_as_interrupt():
                link = dashboard_link(c)
                threads = sum(c.nthreads().values())
                log(f"sweep: {len(pending)} cases on {scheduler or 'a local cluster'} "
                    f"({threads} worker threads now){'; dashboard ' + link if link else ''}")
                bar = Progress(len(cases), skipped, _failed(store, cases), progress, log)

                def keep(case: Case, row: dict[str, Any]) -> None:
                    nonlocal ran
                    store.write(row)
                    ran += 1
                    bar.update(row)

                try:
                    for _ in range(2):  # a second pass for lost cases and bags of failed ones
                        execute(c, pending, keep)
                        pending = store.pending(cases, sweep.spec.keep_bags)
                        if not pending:
                            break
                finally:
                    bar.close()
        except KeyboardInterrupt:
            interrupted = True
    store.merge(cases, sweep.axis_keys, sweep.metrics, csv)
    rows = store.rows()
    statuses = [rows[c.case_id]["status"] for c in cases if c.case_id in rows]
    return SweepResult(store.out, store.table_path, len(cases), sum(s in FINAL for s in statuses),
                       sum(s in FINAL and s != OK for s in statuses), statuses.count(LOST), ran, skipped,
                       interrupted, link, time.perf_counter() - start)


def execute(c: Any, cases: list[Case], on_row: Callable[[Case, dict[str, Any]], None]) -> int:
    """Run ``cases`` on client ``c``, calling ``on_row`` as each finishes; returns how many finished.

    At most a few more cases than worker threads are in flight, so the pool follows the
    cluster's size; on KeyboardInterrupt the ones in flight are cancelled. The cases go out in a
    shuffled (seeded) order: the slow corner of a map does not come last, so the ETA holds and an
    interrupted sweep has covered the whole design thinly rather than part of it fully.
    """
    from distributed import as_completed

    order = list(cases)
    random.Random(0).shuffle(order)  # a spread-out part of the design at any moment: a fair ETA, a useful partial table
    todo = iter(order)
    active: dict[str, tuple[Any, Case]] = {}
    window = _Window(c)
    done = 0

    def submit() -> Any:
        case = next(todo, None)
        if case is None:
            return None
        key = f"drill-sim-case-{case.case_id}" + ("-bag" if case.bag else "")
        future = c.submit(run_case, case, key=key, pure=False)
        active[future.key] = (future, case)
        return future

    queue = as_completed(loop=c.loop)
    try:
        while len(active) < window.size() and (future := submit()) is not None:
            queue.add(future)
        for future in queue:
            _, case = active.pop(future.key)
            try:
                row = future.result()
            except Exception as err:  # noqa: BLE001 (KilledWorker, a lost connection: the case is lost, not the sweep)
                row = lost_row(case, err)
            future.release()
            on_row(case, row)
            done += 1
            while len(active) < window.size() and (future := submit()) is not None:
                queue.add(future)
    finally:
        if active:
            c.cancel([f for f, _ in active.values()])
    return done


def lost_row(case: Case, err: BaseException) -> dict[str, Any]:
    return {"case_id": case.case_id, "index": case.index, "repeat": case.repeat, "inputs": dict(case.inputs),
            "status": LOST, "error": f"{type(err).__name__}: {' '.join(str(err).split())}", "metrics": {},
            "bag": None, "worker": None, "wall_time": None}


class _Window:
    """How many cases to keep in flight: twice the worker threads plus two (re-read every few s)."""

    def __init__(self, c: Any) -> None:
        self.client, self.checked, self.value = c, -math.inf, 4

    def size(self) -> int:
        now = time.monotonic()
        if now - self.checked > 5.0:
            self.checked = now
            self.value = max(4, 2 * sum(self.client.nthreads().values()) + 2)
        return self.value


def _failed(store: Store, cases: list[Case]) -> int:
    rows = store.rows()
    return sum(1 for c in cases if c.case_id in rows and rows[c.case_id].get("status") in FINAL
               and rows[c.case_id]["status"] != OK)


class Progress:
    """Cases done and failed, rate and ETA: a bar on a terminal, a line every 10 s otherwise."""

    def __init__(self, total: int, done: int, failed: int, enabled: bool, log: Callable[[str], None]) -> None:
        self.total, self.done, self.failed, self.log = total, done, failed, log
        self.first, self.start, self.last_line = done, time.monotonic(), time.monotonic()
        self.enabled = enabled
        self.printed = ""
        self.bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, initial=done, unit="case", desc="sweep", dynamic_ncols=True,
                            bar_format="{desc}: {n}/{total} {bar} [{elapsed}<{remaining}{postfix}]")
            self.bar.set_postfix_str(self._postfix(), refresh=True)

    def _rate(self) -> float:
        elapsed = time.monotonic() - self.start
        return (self.done - self.first) / elapsed * 60.0 if elapsed > 0 else 0.0

    def _postfix(self) -> str:
        return f"{self.failed} failed, {self._rate():.1f} cases/min"

    def update(self, row: dict[str, Any]) -> None:
        if row.get("status") in FINAL:
            self.done += 1
            self.failed += row["status"] != OK
        if self.bar is not None:
            self.bar.set_postfix_str(self._postfix(), refresh=False)
            self.bar.update(1)
        elif self.enabled and time.monotonic() - self.last_line > 10.0:
            self._print()

    def line(self) -> str:
        rate = self._rate()
        left = self.total - self.done
        eta = f", ETA {_duration(left / rate * 60.0)}" if rate > 0 and left else ""
        return f"sweep: {self.done}/{self.total} done, {self.failed} failed, {rate:.1f} cases/min{eta}"

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.enabled:
            self._print()

    def _print(self) -> None:
        text = self.line()
        if text != self.printed:
            self.log(text)
            self.printed = text
        self.last_line = time.monotonic()


def _duration(seconds: float) -> str:
    seconds = int(round(seconds))
    h, rest = divmod(seconds, 3600)
    m, s = divmod(rest, 60)
    return f"{h}h{m:02d}m" if h else f"{m}m{s:02d}s"
