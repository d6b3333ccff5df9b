"""``sweep``: a parameter study of missions on Dask distributed, with a table and figures at the end.

``ros2 run bore_tools sweep STUDY.yaml --out DIR`` expands the study (:mod:`bore_tools.study`),
refuses bad input before anything runs (exit 2), and sends every unfinished point to Dask: a
``LocalCluster`` on 127.0.0.1 with one single-threaded worker process per core by default, or an
existing cluster with ``--scheduler tcp://HOST:8786``. A point is the in-process mission
(:func:`bore_bringup.inprocess.run_mission`, no middleware) or, with ``--mode graph``, the
whole ROS graph through ``bringup`` on a ROS domain of its own.

Layout of DIR:

- ``points/<key>/``: one folder per point, ``<key>`` a hash of its effective configuration.
  ``point.json`` (swept values), ``config/robot.yaml``, ``gains.yaml`` and ``plant.yaml`` (the
  effective files), then ``summary.json`` when the point ran, or ``error.json`` when it raised or timed out;
  ``bag/`` with ``--bags`` (graph mode).
- ``results.csv`` (and ``results.parquet`` when pyarrow imports): one row per finished point of
  the study, rebuilt from the point folders after every sweep, so a row is never written twice.
- ``<figure>_vs_<key>.png``: each chosen figure against each swept key.
- ``sweep.log``: one line per point result the client recorded (which worker, how long).

Loss-free: the client alone writes a point's result, once, when its task's result arrives, and
always to a temporary file renamed into place; a rerun skips the points with a result. A worker
killed in the middle of a point loses only that attempt: Dask runs the task again on another
worker, and the client records whichever attempt finishes.
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import json
import logging
import math
import os
import shutil
import signal
import socket
import subprocess
import sys
import tempfile
import threading
import time
import traceback
import uuid
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml
from bore_bringup.inprocess import add_gait_option

from bore_tools.study import Point, Study, StudyError, load_study, plot_columns, valid_sections

EXIT_OK, EXIT_ERROR, EXIT_BAD_INPUT, EXIT_INTERRUPTED = 0, 1, 2, 130
POINTS_SUBDIR = "points"
RESULT_FILES = ("summary.json", "error.json")
DEFAULT_DOMAINS = (80, 101)  # graph mode: ROS domain ids valid everywhere, above the usual ones
EXIT_ENGINE_LOST = 3
DEFAULT_NO_WORKER_TIMEOUT = 60.0  # wall s with no worker before the cluster counts as lost
POLL_S, WORKER_CHECK_S = 0.5, 2.0  # the client's look at finished points, and at the worker count


# --------------------------------------------------------------------------- files


def _write_atomic(path: Path, text: str) -> None:
    """Write ``text`` so a reader (or a rerun after kill -9) sees the whole file or none of it."""
    tmp = path.with_name(f".{path.name}.{uuid.uuid4().hex[:8]}.tmp")
    tmp.write_text(text)
    os.replace(tmp, path)


def _write_json(path: Path, data: Any) -> None:
    _write_atomic(path, json.dumps(data, indent=2) + "\n")


def _yaml_text(header: str, data: dict[str, Any]) -> str:
    return f"# {header}\n" + yaml.safe_dump(data, sort_keys=False, default_flow_style=False)


def point_dir(out: Path, key: str) -> Path:
    return out / POINTS_SUBDIR / key


def is_finished(folder: Path) -> bool:
    """A point is finished when its folder holds a result (summary.json or error.json)."""
    return any((folder / name).exists() for name in RESULT_FILES)


def write_point_inputs(folder: Path, point: Point, key: str, study: Study, mode: str) -> None:
    """point.json and the effective config files, before the point runs (they say what it is)."""
    (folder / "config").mkdir(parents=True, exist_ok=True)
    _write_atomic(
        folder / "config" / "robot.yaml",
        _yaml_text(f"Effective robot parameters of sweep point {key}", point.robot),
    )
    _write_atomic(
        folder / "config" / "plant.yaml",
        _yaml_text(f"Effective soil and plant parameters of sweep point {key}", point.plant),
    )
    _write_atomic(
        folder / "config" / "gains.yaml", _yaml_text(f"Effective gains of sweep point {key}", point.gains)
    )
    _write_json(
        folder / "point.json",
        {
            "key": key,
            "values": point.values,
            "mode": mode,
            "cycles": study.cycles,
            "max_sim_time": study.max_sim_time if mode == "inprocess" else None,
            "study": str(study.path.resolve()),
        },
    )


# --------------------------------------------------------------------------- the worker side


class SweepError(RuntimeError):
    """The sweep cannot go on (e.g. no scheduler); finished points are kept."""


class EngineLost(SweepError):
    """The Dask engine failed (scheduler lost, no worker left, a task the workers cannot run): the
    sweep stops as a whole and leaves the points it was running unfinished, for a plain rerun."""


class PointTimeout(Exception):
    """A point ran past ``--point-timeout``; raised by the point's own thread, between two ticks."""


def _stopped_reason(summary: dict[str, Any], why: str) -> str:
    return "" if summary.get("reached_done") else why


def _run_inprocess(spec: dict[str, Any], deadline: float | None = None) -> dict[str, Any]:
    from bore_bringup.inprocess import run_mission
    from bore_bringup.summary import mission_summary
    from bore_control import config
    from bore_sim.mission.record import STATE_NAMES
    from bore_sim.plant import plant_params_from_dict

    robot = config.robot_params_from_dict(spec["robot"], "sweep point robot.yaml")
    gains = config.gains_from_dict(spec["gains"], "sweep point gains.yaml")
    plant = plant_params_from_dict(spec["plant"], "sweep point plant.yaml", robot)
    res = run_mission(
        max_sim_time=spec["max_sim_time"], robot=robot, gains=gains, plant=plant, wall_deadline=deadline
    )
    if res.wall_deadline_reached:
        raise PointTimeout(res.stopped_reason)
    summary = mission_summary(res.record, robot, gains, plant)
    last = STATE_NAMES.get(int(res.record.state[-1]), "?") if res.record.n else "?"
    # The gait's own reason when it stopped the mission (a state's time limit), else max_sim_time.
    summary["stopped_reason"] = _stopped_reason(
        summary,
        res.stopped_reason
        if res.stopped
        else f"max_sim_time {spec['max_sim_time']:g} s reached in state {last}",
    )
    summary["mission_wall_time_s"] = round(res.wall_time_s, 3)
    summary["run"] = {"mode": "inprocess", "ticks": res.ticks}
    return summary


@contextlib.contextmanager
def _domain(lo: int, hi: int, wait: float = 3600.0) -> Any:
    """A ROS domain id in [lo, hi] that no other graph point on this machine holds.

    File locks, per machine: DDS discovery is limited to localhost, so only graphs on the same
    machine can mix; the kernel drops a lock when its holder dies (kill -9 included).
    """
    import fcntl

    folder = Path(tempfile.gettempdir()) / f"bore-sweep-domains-{os.getuid()}"
    folder.mkdir(exist_ok=True)
    deadline = time.monotonic() + wait
    while True:
        for d in range(lo, hi + 1):
            fh = open(folder / f"{d}.lock", "w")  # noqa: SIM115 (held while the point runs)
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                continue
            try:
                yield d
            finally:
                fh.close()
            return
        if time.monotonic() > deadline:
            raise RuntimeError(f"no free ROS domain id in {lo}-{hi} after {wait:g} s")
        time.sleep(0.5)


def _run_graph(spec: dict[str, Any]) -> dict[str, Any]:
    """The point as the whole graph: ``ros2 run bore_bringup bringup`` with the point's files."""
    tmp = Path(tempfile.mkdtemp(prefix=f"bore-sweep-{spec['key']}-"))
    try:
        (tmp / "robot.yaml").write_text(yaml.safe_dump(spec["robot"], sort_keys=False))
        (tmp / "gains.yaml").write_text(yaml.safe_dump(spec["gains"], sort_keys=False))
        (tmp / "plant.yaml").write_text(yaml.safe_dump(spec["plant"], sort_keys=False))
        run = tmp / "run"
        timeout = spec.get("timeout")
        with _domain(*spec["domains"]) as domain:
            cmd = [
                "ros2",
                "run",
                "bore_bringup",
                "bringup",
                "--quiet",
                "--no-plots",
                "--cycles",
                str(spec["cycles"]),
                "--domain-id",
                str(domain),
                "--robot-config",
                str(tmp / "robot.yaml"),
                "--gains-config",
                str(tmp / "gains.yaml"),
                "--plant-config",
                str(tmp / "plant.yaml"),
                "--out",
                str(run),
            ]
            if timeout:
                cmd += ["--max-wall-time", f"{timeout:g}"]
            env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
            with open(tmp / "bringup.log", "wb") as log:
                proc = subprocess.Popen(
                    cmd, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
                )
                try:
                    # bringup stops itself at --max-wall-time; the margin covers its start and stop.
                    code = proc.wait(timeout=None if not timeout else timeout + 60.0)
                except BaseException:
                    with contextlib.suppress(ProcessLookupError):
                        os.killpg(proc.pid, signal.SIGKILL)
                    proc.wait()
                    raise
        log_tail = (tmp / "bringup.log").read_text(errors="replace").strip().splitlines()[-10:]
        summary_file = run / "summary.json"
        if not summary_file.exists():
            raise RuntimeError(
                f"bringup exited with code {code} and wrote no summary: " + " | ".join(log_tail)
            )
        summary = json.loads(summary_file.read_text())
        from bore_bringup.processes import describe_exit

        # bringup says why it stopped in its last "bringup: ..." line (the folder line comes after).
        said = [line for line in log_tail if line.startswith("bringup: ")]
        why = f"bringup {describe_exit(code)}" + (
            f" ({said[-1][len('bringup: ') :]})" if said and code else ""
        )
        if summary.get("reached_done") and code in (0, 7):
            summary["stopped_reason"] = ""  # DONE (7: with a tick without a held anchor, in the summary)
        elif code == 6 and summary.get("stopped_reason"):
            summary["stopped_reason"] = f"bringup stopped in SAFE_HOLD: {summary['stopped_reason']}"
        else:
            summary["stopped_reason"] = why
        summary["run"] = {**summary.get("run", {}), "mode": "graph", "domain_id": domain, "exit_code": code}
        if spec.get("bags") and (run / "bag").exists():
            # Into the point folder (a file system the client shares): moved whole, then renamed.
            target = Path(spec["point_dir"]) / "bag"
            staging = target.with_name(f".bag.{uuid.uuid4().hex[:8]}.tmp")
            shutil.move(str(run / "bag"), staging)
            try:
                os.replace(staging, target)
            except OSError:  # an earlier attempt of this point got there first
                shutil.rmtree(staging, ignore_errors=True)
            summary["run"]["bag"] = str(target)
        return summary
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def run_point(spec: dict[str, Any]) -> dict[str, Any]:
    """The Dask task of one point (module level in the installed package, so workers import it).

    Never raises for what the point does: the outcome, an error or a timeout, is the result.
    """
    os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    t0 = time.perf_counter()
    out: dict[str, Any] = {"key": spec["key"], "worker": f"{socket.gethostname()}:{os.getpid()}"}
    timeout = spec.get("timeout")
    try:
        if spec["mode"] == "graph":
            out["summary"] = _run_graph(spec)
        else:
            # The mission loop looks at the deadline between ticks (no asynchronous exception, which
            # could land in whatever library code the thread is in, e.g. a GC callback).
            out["summary"] = _run_inprocess(spec, None if not timeout else t0 + timeout)
        out["status"] = "ok"
    except PointTimeout as exc:
        out.update(status="error", error=f"timeout: the point ran past --point-timeout {timeout:g} s ({exc})")
    except Exception as exc:  # the point's own failure is its result; the sweep goes on
        out.update(
            status="error", error=f"{type(exc).__name__}: {exc}", traceback=traceback.format_exc(limit=8)
        )
    out["wall_time_s"] = round(time.perf_counter() - t0, 3)
    return out


# --------------------------------------------------------------------------- results


def record_result(out: Path, key: str, result: dict[str, Any]) -> None:
    """Write a point's result into its folder (the only place results are written)."""
    folder = point_dir(out, key)
    if result.get("status") == "ok":
        summary = dict(result["summary"])
        summary["wall_time_s"] = result.get("wall_time_s")
        summary["worker"] = result.get("worker")
        _write_json(folder / "summary.json", summary)
        with contextlib.suppress(FileNotFoundError):
            (folder / "error.json").unlink()  # an earlier failed attempt (--retry-failed)
    else:
        _write_json(folder / "error.json", {k: v for k, v in result.items() if k != "summary"})
    line = {
        "key": key,
        "status": result.get("status"),
        "worker": result.get("worker"),
        "wall_time_s": result.get("wall_time_s"),
        "time": time.strftime("%Y-%m-%dT%H:%M:%S"),
    }
    with open(out / "sweep.log", "a") as fh:
        fh.write(json.dumps(line) + "\n")


def result_columns(keys: list[str]) -> list[str]:
    return (
        [
            "point",
            "key",
            *keys,
            "status",
            "reached_done",
            "cycles_completed",
            "advancement_mm",
            "face_advance_mm",
        ]
        + [c for c in plot_columns() if c.startswith(("slip_", "peak_pad_force_", "budget_"))]
        + ["ticks_without_held_anchor", "body_wall_contact_ticks", "max_lateral_offset_mm"]
        + ["stopped_reason", "sim_time_s", "wall_time_s", "error", "worker", "run_dir"]
    )


def _row(index: int, key: str, values: dict[str, Any], folder: Path, out: Path) -> dict[str, Any] | None:
    row: dict[str, Any] = {"point": index, "key": key, **values, "run_dir": str(folder.relative_to(out))}
    if (folder / "summary.json").exists():
        s = json.loads((folder / "summary.json").read_text())
        row["status"] = "ok"
        for c in (
            "reached_done",
            "cycles_completed",
            "advancement_mm",
            "face_advance_mm",
            "sim_time_s",
            "ticks_without_held_anchor",
            "body_wall_contact_ticks",
            "max_lateral_offset_mm",
            "stopped_reason",
            "wall_time_s",
            "worker",
        ):
            row[c] = s.get(c)
        for state, per in (s.get("slip_mm") or {}).items():
            for anchor, v in per.items():
                row[f"slip_{state}_{anchor}_mm"] = v
        for pad, v in (s.get("peak_pad_force_n") or {}).items():
            row[f"peak_pad_force_{pad}_n"] = v
        budget = s.get("budget") or {}
        for name in (
            "stroke_thresholds",
            "contraction_shortfall",
            "slip_loss_total",
            "elastic_loss_total",
            "left_over",
        ):
            row[f"budget_{name}_mm"] = budget.get(f"{name}_mm")
        for kind in ("slip", "elastic"):
            for state, per in (budget.get(f"{kind}_loss_mm") or {}).items():
                for anchor, v in per.items():
                    row[f"budget_{kind}_{state}_{anchor}_mm"] = v
        row["error"] = ""
        return row
    if (folder / "error.json").exists():
        e = json.loads((folder / "error.json").read_text())
        # One line in the table (numba's messages span many); error.json keeps the whole message.
        error = " ".join(str(e.get("error", "")).split())[:500]
        row.update(status="error", error=error, wall_time_s=e.get("wall_time_s"), worker=e.get("worker"))
        row["stopped_reason"] = "error"
        return row
    return None


def collect_rows(out: Path, study: Study, keyed: list[tuple[Point, str]]) -> list[dict[str, Any]]:
    """One row per finished point of the study, in design order, read back from the folders."""
    rows = []
    for point, key in keyed:
        row = _row(point.index, key, point.values, point_dir(out, key), out)
        if row is not None:
            rows.append(row)
    return rows


def write_results(out: Path, rows: list[dict[str, Any]], keys: list[str]) -> list[Path]:
    """results.csv (and results.parquet with pyarrow), replaced whole."""
    columns = result_columns(keys)
    tmp = out / f".results.csv.{uuid.uuid4().hex[:8]}.tmp"
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        w.writeheader()
        for row in rows:
            w.writerow({c: "" if row.get(c) is None else row.get(c) for c in columns})
    os.replace(tmp, out / "results.csv")
    written = [out / "results.csv"]
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return written
    table = pa.Table.from_pylist([{c: row.get(c) for c in columns} for row in rows])
    tmp = out / f".results.parquet.{uuid.uuid4().hex[:8]}.tmp"
    pq.write_table(table, tmp)
    os.replace(tmp, out / "results.parquet")
    return [*written, out / "results.parquet"]


def _num(v: Any) -> float | None:
    if isinstance(v, bool):
        return float(v)
    if isinstance(v, (int, float)) and math.isfinite(v):
        return float(v)
    return None


def plot_results(out: Path, rows: list[dict[str, Any]], study: Study) -> list[Path]:
    """Each figure against each swept key; with two grid keys one line per value of the other."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    ok = [r for r in rows if r.get("status") == "ok"]
    written: list[Path] = []
    keys = study.keys
    for fig_name in study.plots:
        for key in keys:
            others = [k for k in keys if k != key]
            fig, ax = plt.subplots(figsize=(6, 4))
            if study.kind == "grid" and len(others) <= 1:
                groups: dict[Any, list[tuple[float, float]]] = {}
                for r in ok:
                    x, y = _num(r.get(key)), _num(r.get(fig_name))
                    if x is not None and y is not None:
                        groups.setdefault(r.get(others[0]) if others else None, []).append((x, y))
                for label, pts in sorted(groups.items(), key=lambda kv: (kv[0] is None, kv[0])):
                    pts.sort()
                    ax.plot(
                        [p[0] for p in pts],
                        [p[1] for p in pts],
                        "o-",
                        label=None if label is None else f"{others[0]} = {label:g}",
                    )
                if others and groups:
                    ax.legend(fontsize=8)
            else:  # random designs (and grids of 3+ keys): every point, the other keys vary too
                pts = [(_num(r.get(key)), _num(r.get(fig_name))) for r in ok]
                pts = [p for p in pts if p[0] is not None and p[1] is not None]
                ax.plot([p[0] for p in pts], [p[1] for p in pts], "o")
            ax.set_xlabel(key)
            ax.set_ylabel(fig_name)
            ax.set_title(f"{fig_name} vs {key} ({len(ok)} points)", fontsize=10)
            ax.grid(True, alpha=0.3)
            fig.tight_layout()
            path = out / f"{fig_name}_vs_{key}.png"
            tmp = path.with_name(f".{path.stem}.{uuid.uuid4().hex[:8]}.tmp.png")
            fig.savefig(tmp, dpi=100)
            plt.close(fig)
            os.replace(tmp, path)
            written.append(path)
    return written


# --------------------------------------------------------------------------- the client side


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


# --------------------------------------------------------------------------- command line


def _domain_range(text: str) -> tuple[int, int]:
    lo, sep, hi = text.partition("-")
    try:
        a, b = int(lo), int(hi if sep else lo)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected LO-HI, e.g. 80-101") from None
    if not 0 <= a <= b <= 101:
        raise argparse.ArgumentTypeError(f"{text!r}: out of range, valid ROS domain ids 0 <= LO <= HI <= 101")
    return a, b


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected a number of seconds") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"{text!r}: out of range, valid (0, inf)")
    return v


def _workers(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected an integer") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"{text!r}: out of range, valid [1, inf)")
    return v


def parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="sweep",
        description="Run a parameter study (grid or Latin hypercube) of missions on Dask; write "
        "DIR/results.csv, one folder per point and the figures.",
        epilog=f"Dotted keys: the section decides the file ({valid_sections()}); "
        "a robot., gains. or plant. prefix is accepted.",
    )
    p.add_argument("study", type=Path, help="study YAML file (cycles, grid or random, plots)")
    p.add_argument(
        "--out", type=Path, required=True, help="output folder (reused: finished points are skipped)"
    )
    p.add_argument(
        "--mode",
        choices=("inprocess", "graph"),
        default="inprocess",
        help="inprocess: the mission without middleware (default); graph: the ROS graph via bringup",
    )
    p.add_argument("--scheduler", help="address of an existing Dask scheduler, e.g. tcp://HOST:8786")
    p.add_argument("--workers", type=_workers, help="local worker processes (default: one per core)")
    p.add_argument(
        "--point-timeout", type=_positive, help="wall seconds after which a point is recorded as an error"
    )
    p.add_argument("--bags", action="store_true", help="keep each point's bag (graph mode only)")
    p.add_argument("--retry-failed", action="store_true", help="run the points that ended in an error again")
    p.add_argument(
        "--robot-config", type=Path, help="base robot file (default $BORE_ROBOT_CONFIG or packaged)"
    )
    p.add_argument(
        "--gains-config", type=Path, help="base gains file (default $BORE_GAINS_CONFIG or packaged)"
    )
    p.add_argument(
        "--plant-config", type=Path, help="base plant file (default $BORE_PLANT_CONFIG or packaged)"
    )
    p.add_argument(
        "--domain-ids",
        type=_domain_range,
        default=DEFAULT_DOMAINS,
        metavar="LO-HI",
        help="graph mode: ROS domain ids the points may use, one per running point (default 80-101)",
    )
    p.add_argument(
        "--no-worker-timeout",
        type=_positive,
        default=DEFAULT_NO_WORKER_TIMEOUT,
        metavar="S",
        help="wall seconds with no Dask worker after which the sweep stops as failed, exit 3 "
        f"(default {DEFAULT_NO_WORKER_TIMEOUT:g})",
    )
    p.add_argument("--no-dashboard", action="store_true", help="do not print the dashboard link")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    add_gait_option(p)
    return p


def main(argv: list[str] | None = None) -> int:
    args = parser().parse_args(argv)
    problems = []
    if args.bags and args.mode != "graph":
        problems.append("--bags: in-process points record no bag; use it with --mode graph")
    if args.workers is not None and args.scheduler:
        problems.append(
            "--workers: sets the local cluster's size; an existing cluster (--scheduler) has its own"
        )
    if args.out.exists() and not args.out.is_dir():
        problems.append(f"--out {args.out}: exists and is not a folder")
    try:
        study = load_study(args.study, args.robot_config, args.gains_config, args.plant_config, args.gait)
    except StudyError as exc:
        problems.extend(exc.problems)
        study = None
    if problems or study is None:
        print("sweep: refusing to start, bad input:\n  " + "\n  ".join(problems), file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        return _run_cli(args, study)
    except SweepError as exc:
        print(f"sweep: {exc}", file=sys.stderr)
        return EXIT_ERROR


def _run_cli(args: argparse.Namespace, study: Study) -> int:
    return run_sweep(
        study,
        args.out,
        mode=args.mode,
        scheduler=args.scheduler,
        workers=args.workers,
        point_timeout=args.point_timeout,
        bags=args.bags,
        retry_failed=args.retry_failed,
        dashboard=not args.no_dashboard,
        progress=not args.no_progress,
        domains=args.domain_ids,
        no_worker_timeout=args.no_worker_timeout,
    )


if __name__ == "__main__":
    sys.exit(main())
