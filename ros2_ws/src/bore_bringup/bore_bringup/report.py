"""The report of a mission: summary.json from the bag, the table, the figures and the video."""

from __future__ import annotations

import json
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from bore_bringup.exit_codes import EXIT_ANCHORAGE, EXIT_OK, EXIT_STOPPED
from bore_bringup.processes import cpu_seconds, vm_hwm_kb

if TYPE_CHECKING:
    from bore_bringup.runner import Bringup
    from bore_bringup.supervisor import NodeDied


class Report:
    """The report of one mission, written once it has ended: it reads what the mission
    (:class:`bore_bringup.runner.Bringup`) and its supervision recorded, and keeps no state of its own."""

    def __init__(self, mission: Bringup) -> None:
        self.mission = mission

    def cpu_ms_per_tick(self, ticks: int) -> dict[str, float] | None:
        """CPU milliseconds per lockstep tick of every process, over the mission (start to DONE)."""
        start, end = self.mission.cpu_at_start, self.mission.cpu_at_end
        if not start or not end or ticks <= 0:
            return None
        rows = {n: round(1000.0 * (end[n] - start[n]) / ticks, 3) for n in end if n in start}
        rows["total"] = round(sum(rows.values()), 3)
        return rows

    def finish(
        self, code: int, died: NodeDied | None, exit_codes: dict[str, int | None], write_plots: bool = True
    ) -> int:
        """summary.json (from the bag), the table, the figures; returns the exit code: ``code``, or
        EXIT_ANCHORAGE if a mission that ended (DONE or stopped) had a tick with no held anchor."""
        bag = self.mission.out / "bag"
        if not (bag / "metadata.yaml").exists():
            return code
        from bore_control.config import load_gains
        from bore_sim.mission.bagio import parameter_changes, read_record, topic_counts
        from bore_sim.mission.faultcheck import hold_events

        from bore_bringup.summary import (
            anchorage_broken,
            compute_summary,
            controller_profile,
            format_table,
        )

        resolved = self.mission.cfg.resolved()
        dt = 1.0 / resolved["control_rate_hz"]
        try:
            rec = read_record(bag, dt)
            summary = compute_summary(
                rec,
                holding_force=resolved["holding_force_n"],
                cycles_target=resolved["cycles"],
                stroke_max=resolved["bpm_stroke_max_m"],
                pad_tangential_stiffness=resolved["pad_tangential_stiffness_n_m"],
                stopped_reason=self.mission.stopped_reason
                if code == EXIT_STOPPED
                else ("" if code == EXIT_OK else f"bringup exit code {code}"),
                feed_limits=self.mission.cfg.feed_limits(),
                gait=resolved["gait"],
                controller=controller_profile(load_gains()),
            )
            summary["holds"] = hold_events(bag)
        except Exception as exc:  # noqa: BLE001 - a summary of a broken run must not hide the cause
            self.mission.error(f"could not summarise the bag: {type(exc).__name__}: {exc}")
            return code
        if code in (EXIT_OK, EXIT_STOPPED) and anchorage_broken(summary):
            self.mission.error(
                f"anchorage invariant broken: {summary.get('ticks_without_held_anchor')} ticks without a "
                f"held anchor (exit {EXIT_ANCHORAGE})"
            )
            code = EXIT_ANCHORAGE
        now = time.monotonic()
        t0 = self.mission.t_mission_start or now
        t1 = self.mission.t_mission_end or now
        summary["mission_wall_time_s"] = round(t1 - t0, 3)
        summary["wall_time_s"] = round(t1 - t0, 3)
        summary["startup_wall_time_s"] = round(t0 - self.mission.t_start, 3)
        sim_t = summary.get("sim_time_s") or 0.0
        summary["real_time_factor"] = round(sim_t / (t1 - t0), 3) if t1 > t0 else None
        peak = self.mission.own_peak_kb if self.mission.own_peak_kb is not None else vm_hwm_kb()
        if self.mission.supervisor is not None:
            peak += self.mission.supervisor.peak_rss_kb()
        summary["peak_rss_mb"] = round(peak / 1024.0, 1)
        summary["run"] = {
            "exit_code": code,
            "mode": "composed" if self.mission.composed else "processes",
            "executor": self.mission.executor_kind,
            "mission": resolved,
            "nodes": self._node_records(),
            "node_exit_codes": exit_codes,
            "cpu_s": {
                "bringup": round(
                    self.mission.own_cpu_s if self.mission.own_cpu_s is not None else cpu_seconds(), 2
                ),
                **(self.mission.supervisor.cpu_seconds() if self.mission.supervisor is not None else {}),
            },
            "cpu_ms_per_tick": self.cpu_ms_per_tick(int(round(sim_t / dt))),
            "died": None
            if died is None
            else {"node": died.name, "exit_code": died.code, "stderr": died.stderr},
            "topic_counts": topic_counts(bag),
            "bag": str(bag),
        }
        summary["faults"] = self._fault_summary(bag, rec, summary)
        try:
            summary["parameter_changes"] = parameter_changes(bag, dt)
        except Exception as exc:  # noqa: BLE001 - reported, the rest of the summary stands
            summary["parameter_changes"] = {"error": f"{type(exc).__name__}: {exc}"}
        bore = self._bore_path(bag, summary, dt)
        if self.mission.cfg.steer is not None and bore is not None:
            summary.update(self._steer_summary(bore))
        if self.mission.cfg.plan is not None and bore is not None:
            summary.update(self._plan_summary(bore))
        (self.mission.out / "summary.json").write_text(json.dumps(summary, indent=2, sort_keys=False) + "\n")
        if write_plots and bore is not None:
            try:
                from bore_sim.mission.steer import plot_bore_path

                steer = self.mission.cfg.steer
                plot_bore_path(bore, self.mission.out / "bore_path.png", f"steer {_steer_text(steer)} deg")
            except Exception as exc:  # noqa: BLE001
                self.mission.error(f"could not plot the bore: {type(exc).__name__}: {exc}")
        if write_plots:
            try:
                from bore_sim.mission.plots import plot_all

                plot_all(
                    rec.slice(min(rec.n, (summary["mission_end_tick"] or rec.n) + 1 - int(rec.tick[0])))
                    if rec.n
                    else rec,
                    self.mission.out,
                )
            except Exception as exc:  # noqa: BLE001
                self.mission.error(f"could not plot: {type(exc).__name__}: {exc}")
        if write_plots and self.mission.video and rec.n:
            try:
                from bore_sim.mission.video import render_video

                end = min(rec.n, (summary["mission_end_tick"] or rec.n) + 1 - int(rec.tick[0]))
                render_video(rec.slice(end), self.mission.out, bore=bore)
            except Exception as exc:  # noqa: BLE001
                self.mission.error(f"could not render the video: {type(exc).__name__}: {exc}")
        if not self.mission.quiet:
            print(format_table(summary), file=self.mission.stream, flush=True)
        print(f"output: {self.mission.out.resolve()}", file=self.mission.stream, flush=True)
        return code

    def _bore_path(self, bag: Path, summary: dict[str, Any], dt: float) -> Any:
        """The bored axis at the mission's end tick (the in-process loop's ``bore_path``), from the
        bag's /bore/path; None without one."""
        from bore_sim.mission.bagio import read_bore_path

        end = summary.get("mission_end_tick")
        try:
            return read_bore_path(bag, None if end is None else end * dt)
        except Exception as exc:  # noqa: BLE001 - reported, the rest of the summary stands
            self.mission.error(f"could not read /bore/path: {type(exc).__name__}: {exc}")
            return None

    def _steer_summary(self, bore: Any) -> dict[str, Any]:
        """summary.json's ``steer``, ``bore_path`` and ``curvature_radius_m``, as the in-process loop's."""
        from bore_control.config import load_gains, load_robot_params, with_overrides
        from bore_sim.mission.steer import steer_summary
        from bore_sim.plant import load_plant_params

        from bore_bringup.inprocess import steered_run

        cfg = self.mission.cfg
        steer, _changes, margin, _problems = cfg.steer_setup()
        robot = load_robot_params()
        robot = with_overrides(robot, **cfg.robot_overrides()) if cfg.screws is not None else robot
        return steer_summary(bore, steered_run(robot, steer, load_gains(), load_plant_params(), margin))

    def _plan_summary(self, bore: Any) -> dict[str, Any]:
        """summary.json's ``plan``, ``tracking_error_mm`` and ``final_position_error_mm`` from the bag's
        bored axis (its last section: where the bit's tip ended), as the in-process loop's; the
        estimate's error needs the true tip beside the estimate, which only the in-process loop has."""
        from bore_control.config import load_gains, load_robot_params
        from bore_sim.plant import load_plant_params

        from bore_bringup.plan_mission import start_pose, tracking_summary

        robot = load_robot_params()
        origin, _ = start_pose(robot, load_plant_params(robot=robot), load_gains().gait.anchoring_force)
        import numpy as np

        cut = np.asarray(bore, dtype=float) - origin
        out = tracking_summary(self.mission.cfg.plan_setup()[0], cut, cut[-1])
        out["estimate_error_mm"] = None
        return out

    def _node_records(self) -> dict[str, dict[str, Any]]:
        """Per node: its executable (``package/executable``, or ``--node-command`` when another
        program ran), its parameters, and the command lines that ran (one per start; composed: none)."""
        ran: dict[str, list[list[str]]] = {}
        if self.mission.supervisor is not None:
            children = sorted(
                self.mission.supervisor.retired + self.mission.supervisor.children, key=lambda c: c.instance
            )
            for c in children:
                ran.setdefault(c.name, []).append(list(c.command))
        records: dict[str, dict[str, Any]] = {}
        for s in self.mission.specs:
            records[s.name] = {
                "executable": "--node-command" if s.command is not None else f"{s.package}/{s.executable}",
                "parameters": s.parameters,
                "commands": ran.get(s.name, []),
            }
        return records

    def _all_pids(self) -> list[int]:
        """Every node process started (restarted ones included), for a leak check after the run."""
        if self.mission.supervisor is None:
            return []
        return sorted(c.pid for c in self.mission.supervisor.children + self.mission.supervisor.retired)

    def _fault_summary(self, bag: Path, rec: Any, summary: dict[str, Any]) -> dict[str, Any]:
        """What was injected, what happened, and the invariants (all must be 0)."""
        from bore_control.gait import GaitState
        from bore_sim.mission.faultcheck import fault_invariants, outages

        try:
            invariants = fault_invariants(bag, rec)
        except Exception as exc:  # noqa: BLE001 - reported, the rest of the summary stands
            invariants = {"error": f"{type(exc).__name__}: {exc}"}
        lost = (
            outages(rec, self.mission.supervision.events, rec.dt, int(GaitState.SAFE_HOLD)) if rec.n else []
        )
        invariants["ticks_without_held_anchor"] = summary.get("ticks_without_held_anchor")
        return {
            "injected": list(self.mission.cfg.faults),
            "seed": self.mission.cfg.fault_seed,
            "restart_policy": self.mission.supervision.restart_policy,
            "restarts": dict(self.mission.supervision.restarts),
            "node_pids": self._all_pids(),
            "removed_shm": list(self.mission.supervisor.removed_shm)
            if self.mission.supervisor is not None
            else [],
            "leaked_shm": self.mission.supervisor.leaked_shm() if self.mission.supervisor is not None else [],
            "shm_files": self.mission.supervisor.shm_files() if self.mission.supervisor is not None else [],
            "kills_not_reached": [f.text for f in self.mission.supervision.pending_kills],
            "events": self.mission.supervision.events,
            # kill to resumed mission, sim s
            "outages": lost,
            "invariants": invariants,
        }


def _steer_text(steer: tuple[float, float] | None) -> str:
    """``--steer`` as the in-process loop titles bore_path.png ("0,0" without one)."""
    return "0,0" if steer is None else f"{steer[0]:g},{steer[1]:g}"
