"""The client side of a sweep: the points to run, the Dask cluster (a local one or an existing
scheduler), the results recorded as they arrive, and a lost engine told apart from a point's failure."""

from __future__ import annotations

import contextlib
import logging
import os
import sys
import threading
import time
import uuid
from collections.abc import Iterable
from pathlib import Path
from typing import Any

from bore_tools.sweep.plots import plot_results
from bore_tools.sweep.results import (
    collect_rows,
    is_finished,
    point_dir,
    record_result,
    write_point_inputs,
    write_results,
)
from bore_tools.sweep.runner import DEFAULT_DOMAINS, run_point
from bore_tools.sweep.study import Point, Study

EXIT_OK, EXIT_ERROR, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
EXIT_ENGINE_LOST = 3
DEFAULT_NO_WORKER_TIMEOUT = 60.0  # wall s with no worker before the cluster counts as lost
POLL_S, WORKER_CHECK_S = 0.5, 2.0  # the client's look at finished points, and at the worker count


class SweepError(RuntimeError):
    """The sweep cannot go on (e.g. no scheduler); finished points are kept."""


class EngineLost(SweepError):
    """The Dask engine failed (scheduler lost, no worker left, a task the workers cannot run): the
    sweep stops as a whole and leaves the points it was running unfinished, for a plain rerun."""


def _has_bokeh() -> bool:
    try:
        import bokeh  # noqa: F401  (the dashboard's pages need it)
    except ImportError:
        return False
    return True


def _local_cluster(workers: int) -> Any:
    from distributed import LocalCluster

    return LocalCluster(
        n_workers=workers,
        threads_per_worker=1,  # one mission per process: the loop is pure Python and holds the GIL
        processes=True,
        host="127.0.0.1",
        # The scheduler's HTTP server always runs; a free port on loopback keeps sweeps apart.
        dashboard_address="127.0.0.1:0",
        silence_logs=logging.ERROR,
    )


def _dashboard_link(client: Any, local: bool) -> str | None:
    """The dashboard's address, when the cluster has one: locally when bokeh can draw it; on an
    existing cluster a thread prints the link once its page is seen served (the scheduler's HTTP
    server runs also without a dashboard, ``--no-dashboard`` or no bokeh where it runs, and the first
    page of a dashboard can take seconds on a loaded machine: the sweep does not wait for it)."""
    try:
        if "dashboard" not in client.scheduler_info().get("services", {}):
            return None
        link = client.dashboard_link
    except Exception:  # no link is only a missing convenience
        return None
    if local:
        return link if _has_bokeh() else None

    def confirm() -> None:
        import urllib.request

        try:
            with urllib.request.urlopen(link, timeout=60) as page:
                body = page.read(65536).decode(errors="replace").lower()
        except Exception:  # no page: no link
            return
        if page.status == 200 and "needs bokeh" not in body:
            print(f"sweep: dashboard {link}", flush=True)

    threading.Thread(target=confirm, name="dashboard-check", daemon=True).start()
    return None


def run_sweep(
    study: Study,
    out: Path,
    *,
    mode: str = "inprocess",
    scheduler: str | None = None,
    workers: int | None = None,
    point_timeout: float | None = None,
    bags: bool = False,
    retry_failed: bool = False,
    dashboard: bool = True,
    progress: bool = True,
    domains: tuple[int, int] = DEFAULT_DOMAINS,
    no_worker_timeout: float = DEFAULT_NO_WORKER_TIMEOUT,
) -> int:
    """Run every unfinished point of ``study`` into ``out``; results and figures at the end."""
    out.mkdir(parents=True, exist_ok=True)
    keyed = [(p, p.key(mode, study.max_sim_time if mode == "inprocess" else None)) for p in study.points]
    todo = []
    for point, key in keyed:
        folder = point_dir(out, key)
        if retry_failed and (folder / "error.json").exists() and not (folder / "summary.json").exists():
            todo.append((point, key))
        elif not is_finished(folder):
            todo.append((point, key))
    done_before = len(keyed) - len(todo)
    print(
        f"sweep: {len(keyed)} points, {done_before} finished already, {len(todo)} to run ({mode})", flush=True
    )
    interrupted = False
    lost: EngineLost | None = None
    if todo:
        for point, key in todo:
            write_point_inputs(point_dir(out, key), point, key, study, mode)
        try:
            interrupted = _run_points(
                todo,
                out,
                study,
                mode=mode,
                scheduler=scheduler,
                workers=workers,
                point_timeout=point_timeout,
                bags=bags,
                dashboard=dashboard,
                progress=progress,
                domains=domains,
                done_before=done_before,
                no_worker_timeout=no_worker_timeout,
            )
        except EngineLost as exc:
            lost = exc
    rows = collect_rows(out, study, keyed)
    files = write_results(out, rows, study.keys)
    if rows:
        files += plot_results(out, rows, study)
    n_err = sum(1 for r in rows if r["status"] == "error")
    print(
        f"sweep: {len(rows)} of {len(keyed)} points have results ({n_err} with an error); "
        f"{'interrupted, finished points kept; ' if interrupted else ''}results: {out / 'results.csv'}",
        flush=True,
    )
    if lost is not None:
        unfinished = len(keyed) - len(rows)
        print(
            f"sweep: stopped, the engine failed: {lost}; {unfinished} point{'s' if unfinished != 1 else ''} "
            "left unfinished (a rerun of the same command runs them)",
            file=sys.stderr,
            flush=True,
        )
        return EXIT_ENGINE_LOST
    return EXIT_INTERRUPTED if interrupted else EXIT_OK


def _run_points(
    todo: list[tuple[Point, str]],
    out: Path,
    study: Study,
    *,
    mode: str,
    scheduler: str | None,
    workers: int | None,
    point_timeout: float | None,
    bags: bool,
    dashboard: bool,
    progress: bool,
    domains: tuple[int, int],
    done_before: int,
    no_worker_timeout: float = DEFAULT_NO_WORKER_TIMEOUT,
) -> bool:
    """Submit the points and record each result as it arrives; True when interrupted (Ctrl-C)."""
    from distributed import Client
    from tqdm import tqdm

    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")  # local workers inherit it
    cluster = None
    client = None
    bar = None
    try:
        # The sweep reports a lost scheduler itself, in one line: the client's own log of its
        # reconnection attempts (a traceback per attempt) would bury it.
        logging.getLogger("distributed.client").setLevel(logging.CRITICAL)
        if scheduler:
            try:
                client = Client(scheduler, timeout=30)
            except (OSError, TimeoutError) as exc:
                raise SweepError(f"cannot reach the Dask scheduler {scheduler}: {exc}") from None
            where = f"cluster {scheduler}"
        else:
            n = workers or len(os.sched_getaffinity(0))
            cluster = _local_cluster(n)
            client = Client(cluster)
            where = f"local cluster, {n} worker process{'es' if n != 1 else ''} on 127.0.0.1"
        link = _dashboard_link(client, local=cluster is not None) if dashboard else None
        print(f"sweep: {where}" + (f"; dashboard {link}" if link else ""), flush=True)
        nonce = uuid.uuid4().hex[:6]  # task keys of this sweep only (a rerun may share the cluster)
        futures = {}
        for point, key in todo:
            spec = {
                "key": key,
                "mode": mode,
                "robot": point.robot,
                "gains": point.gains,
                "plant": point.plant,
                "cycles": study.cycles,
                "max_sim_time": study.max_sim_time,
                "plan": study.plan,
                "timeout": point_timeout,
                "bags": bags,
                "point_dir": str(point_dir(out, key).resolve()),
                "domains": domains,
            }
            fut = client.submit(run_point, spec, key=f"bore-point-{key}-{nonce}", pure=False)
            futures[fut] = key
        total = done_before + len(todo)
        bar = tqdm(
            total=total,
            initial=done_before,
            unit="point",
            desc="sweep",
            disable=not progress,
            file=sys.stderr,
            dynamic_ncols=True,
            mininterval=0.5,
        )
        _collect(client, futures, out, todo, bar, where, no_worker_timeout)
        return False
    except KeyboardInterrupt:
        return True
    finally:
        if bar is not None:
            bar.close()
        # Interrupted: the unfinished tasks are dropped with the client (their points stay unfinished).
        if client is not None:
            with contextlib.suppress(Exception):
                client.close(timeout=10)
        if cluster is not None:
            with contextlib.suppress(Exception):
                cluster.close(timeout=20)


def _collect(
    client: Any,
    futures: dict[Any, str],
    out: Path,
    todo: list[tuple[Point, str]],
    bar: Any,
    where: str,
    no_worker_timeout: float,
) -> None:
    """Record each point's result as it arrives; raise :class:`EngineLost` when the engine fails.

    A point's own failure (its result says error, or :class:`~distributed.KilledWorker`: the task
    killed every worker it was tried on) is recorded as that point's error. Everything else ends the
    sweep as a whole, recording nothing for the points in flight (a plain rerun runs them): the
    scheduler lost (the client cancels every future and leaves ``running``), no worker for
    ``no_worker_timeout`` wall seconds, or a task that raised in Dask rather than in the point
    (``run_point`` never raises for what its point does, e.g. the project missing on a worker).
    """
    from asyncio import CancelledError

    from distributed import KilledWorker, wait
    from distributed.client import FuturesCancelledError

    pending = set(futures)
    no_worker_since: float | None = None
    next_check = 0.0
    while pending:
        try:
            done, pending = wait(pending, timeout=POLL_S, return_when="FIRST_COMPLETED")
        except TimeoutError:
            done = set()
        except (FuturesCancelledError, CancelledError) as exc:
            # The client cancels every future when it loses the scheduler (scheduler-connection-lost).
            why = "its tasks were cancelled"
            reasons = [line.strip() for line in str(exc).splitlines() if "for reason:" in line]
            if reasons:
                why += f" ({reasons[0].split('for reason:', 1)[1].strip().rstrip('.')})"
            raise EngineLost(f"lost the Dask scheduler ({where}): {why}") from None
        for fut in done:
            key = futures[fut]
            if fut.status == "cancelled":
                raise EngineLost(f"lost the Dask scheduler ({where}): its tasks were cancelled")
            if fut.status == "error":
                exc = fut.exception()
                if not isinstance(exc, KilledWorker):
                    raise EngineLost(f"Dask could not run point {key}: {type(exc).__name__}: {exc}")
                result = {"key": key, "status": "error", "error": f"{type(exc).__name__}: {exc}"}
            else:
                result = fut.result()
            record_result(out, key, result)
            bar.update(1)
            if result.get("status") != "ok":
                first = str(result.get("error", "")).strip().splitlines()[:1]
                bar.write(f"sweep: point {key} {point_values(todo, key)}: {first[0] if first else '?'}")
        if not pending:
            break
        if client.status != "running":
            raise EngineLost(f"lost the Dask scheduler ({where}): client {client.status}")
        now = time.monotonic()
        if now < next_check:
            continue
        next_check = now + WORKER_CHECK_S
        try:
            workers = len(client.nthreads())
        except Exception:  # the scheduler went away between two looks: the status says so next
            continue
        if workers:
            no_worker_since = None
        elif no_worker_since is None:
            no_worker_since = now
        elif now - no_worker_since > no_worker_timeout:
            raise EngineLost(f"no Dask worker for {no_worker_timeout:g} s ({where})")


def point_values(todo: Iterable[tuple[Point, str]], key: str) -> dict[str, Any]:
    return next((p.values for p, k in todo if k == key), {})
