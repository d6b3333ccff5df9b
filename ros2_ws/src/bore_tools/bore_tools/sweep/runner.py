"""One point of a sweep, on a Dask worker: the in-process mission, or the whole graph through
``bringup`` on a ROS domain of its own; its outcome (a summary, an error or a timeout) is the result."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import tempfile
import time
import traceback
import uuid
from pathlib import Path
from typing import Any

import yaml

DEFAULT_DOMAINS = (80, 101)  # graph mode: ROS domain ids valid everywhere, above the usual ones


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
    plan = None
    if spec.get("plan") is not None:
        from bore_tools.sweep.study import plan_setup

        plan = plan_setup(spec["plan"])
        robot = config.with_overrides(robot, dpm__screws="independent", bpm__screws="independent")
    res = run_mission(
        max_sim_time=spec["max_sim_time"],
        robot=robot,
        gains=gains,
        plant=plant,
        wall_deadline=deadline,
        plan=plan,
        # a plan's cycles are as many as it needs: the study's cycles cap them
        cycles=None if plan is None else spec["cycles"],
    )
    if res.wall_deadline_reached:
        raise PointTimeout(res.stopped_reason)
    robot, gains = res.parameters  # a plan's stroke margin and cycles applied
    summary = mission_summary(res.record, robot, gains, plant)
    if res.planned is not None:
        from bore_bringup.plan_mission import plan_summary

        summary.update(plan_summary(res.planned, res.bore_path))
        if not res.reached_done:  # the gait's DONE at the cycle cap, short of the plan's end
            summary["reached_done"], summary["stopped_reason"] = False, res.stopped_reason
    last = STATE_NAMES.get(int(res.record.state[-1]), "?") if res.record.n else "?"
    # The gait's own reason when it stopped the mission (a state's time limit), else max_sim_time.
    summary["stopped_reason"] = _stopped_reason(
        summary,
        res.stopped_reason
        if res.stopped or res.planned is not None  # a plan's run names its own end (the cycle cap)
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
