"""``bench``: the default mission three ways, timed; ends with one JSON line.

(a) ``graph``: ``bringup`` in lockstep, every node its own process;
(b) ``composed``: ``bringup --composed``, every node in one process sharing one executor, still
    talking over ROS topics;
(c) ``inprocess``: ``python -m bore_bringup.inprocess``, the same core code (BoreWorld, control
    laws, GaitStateMachine) in one loop, no middleware.

Each runs in its own process(es); wall time is the mission's (gait start to DONE, start-up not
included; start-up is printed apart), real-time factor = sim time / wall time, peak resident
memory = the sum of the peak RSS (VmHWM) of every process of the mode. The last line is JSON:
``{"rtf_graph", "rtf_composed", "rtf_inprocess", "graph_over_inprocess", "rss_mb",
"cpu_ms_per_tick_graph", ..., "rtf_inprocess_by_engine", ...}``. Targets on the 2-core machine:
(a) >= 3x, (b) >= 3x, (c) >= 25x, all < 1 GB. The graph and composed modes also print the CPU
milliseconds per tick of each process (bringup's row is the recorder, the services and the supervisor;
composed: every node), measured from the mission's start to DONE, so a regression shows where it is.

``--engine both|pybullet|mujoco`` (default both): the plant's multibody engine; ``both`` runs every mode
on each engine back to back (PyBullet first) and ends with their table side by side (mode, real-time
factor of each, the in-process loop's on its own CPU time); the JSON's ``rtf_<mode>`` are then
PyBullet's and ``rtf_<mode>_by_engine`` holds both (one engine: that one alone). The in-process
mode also prints where its loop's wall time goes per tick (world, gait, controllers, record).

Faults: ``--fault SPEC`` (repeatable), ``--fault-seed``, ``--restart``, ``--command-timeout`` go to
bringup in the graph and composed modes (kill faults need the graph: in composed mode they are
refused by bringup). The in-process loop has no messages to lose and no node to kill: with
faults it is skipped and says so. ``--fault-matrix`` runs the fault-free mission and then each
fault of :data:`FAULT_MATRIX` alone (graph mode, ``--cycles 1`` unless given) and prints the
table: the invariants (all must be 0) and the advancement against the fault-free run.

``--soak N``: one mission (graph mode) long enough for N SIGKILLs of randomly chosen
nodes (the five controllers and the gait, never the simulator) at random sim times, drawn from
``--soak-seed``; every node is restarted and the gait resumed each time. It ends with one JSON
line: ``violations`` (ticks without a held anchor + missing ticks + non-finite joint states),
``restarts``, ``max_rejoin_wall_s`` (restart to resumed gait, wall), ``max_outage_sim_s`` (kill to
resumed mission, sim time), ``leaked_processes`` (node
processes alive after bringup exited), ``leaked_shm`` (Fast DDS files in /dev/shm a node mapped whose
owner is gone, after the run), ``rss_growth`` (the largest ratio, over the nodes, of a node's peak RSS
at the last restart to that at the first).
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from bore_bringup.processes import child_environment, resolve_executable

MODES = ("graph", "composed", "inprocess")
TARGETS = {"graph": 3.0, "composed": 3.0, "inprocess": 25.0}
RSS_LIMIT_MB = 1024.0
#: The faults of the issue-7 table, each in the phase where it matters most (1-cycle mission).
FAULT_MATRIX = (
    "kill:fam_controller@CONTRACTING_BPM+0.5",  # the FAM is the only anchor
    "kill:bam_controller@ELONGATING_BPM+0.5",  # the BAM is the only anchor, the BPM pushes on it
    "kill:bpm_controller@ELONGATING_BPM+1",
    "kill:dpm_controller@DRILLING+20",
    "kill:ehm_controller@DRILLING+20",
    "kill:gait_state_machine@DRILLING+20",
    "drop:/fam/command=0.1;drop:/bam/command=0.1;drop:/dpm/command=0.1;drop:/bpm/command=0.1;"
    "drop:/ehm/command=0.1",
    "drop:/gait/activation=0.1",
    "delay:/bpm/command=0.05;delay:/dpm/command=0.05",
    "nan:/dpm/command@20-25",
    "freeze:/fam/state@96-101",
)


def mode_command(mode: str, out: Path, extra: list[str]) -> list[str]:
    if mode == "inprocess":
        return [sys.executable, "-m", "bore_bringup.inprocess", "--out", str(out), "--quiet", *extra]
    cmd = resolve_executable("bore_bringup", "bringup", "bore_bringup.bringup")
    cmd += ["--out", str(out), "--quiet", "--no-plots", *extra]
    if mode == "composed":
        cmd.append("--composed")
    return cmd


def run_mode(mode: str, out: Path, extra: list[str], timeout: float, domain_id: int) -> dict[str, Any]:
    cmd = mode_command(mode, out, extra)
    t0 = time.monotonic()
    env = child_environment()
    env["ROS_DOMAIN_ID"] = str(domain_id)
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=timeout)
    total = time.monotonic() - t0
    summary_path = out / "summary.json"
    result: dict[str, Any] = {"mode": mode, "exit_code": proc.returncode, "total_wall_s": round(total, 2)}
    if not summary_path.exists():
        result["error"] = (proc.stderr or proc.stdout)[-2000:]
        return result
    s = json.loads(summary_path.read_text())
    result.update(
        sim_time_s=s.get("sim_time_s"),
        wall_time_s=s.get("mission_wall_time_s"),
        startup_wall_time_s=s.get("startup_wall_time_s"),
        rtf=s.get("real_time_factor"),
        cpu_rtf=s.get("cpu_real_time_factor"),
        rss_mb=s.get("peak_rss_mb"),
        advancement_mm=s.get("advancement_mm"),
        cycles_completed=s.get("cycles_completed"),
        reached_done=s.get("reached_done"),
        cpu_ms_per_tick=(s.get("run") or {}).get("cpu_ms_per_tick"),
        wall_ms_per_tick=(s.get("run") or {}).get("wall_ms_per_tick"),
    )
    if proc.returncode != 0:
        result["error"] = proc.stderr[-2000:]
    return result


def format_engine_table(by_engine: dict[str, dict[str, dict[str, Any]]]) -> str:
    """The modes' real-time factors, one row per mode, one column per engine (wall; the in-process loop's
    on its own CPU time in brackets); a failed run is ``failed``."""
    engines = list(dict.fromkeys(e for runs in by_engine.values() for e in runs))
    lines = ["  engines side by side (real-time factor, wall; in-process: [on its own CPU time]):"]
    lines.append(f"    {'mode':<10}" + "".join(f"{e:>22}" for e in engines))
    for mode, runs in by_engine.items():
        cells = []
        for engine in engines:
            r = runs.get(engine, {})
            if r.get("rtf") is None:
                cells.append("failed" if engine in runs else "-")
                continue
            cell = f"{r['rtf']:.2f}x"
            if r.get("cpu_rtf"):
                cell += f" [{r['cpu_rtf']:.2f}x]"
            cells.append(cell)
        lines.append(f"    {mode:<10}" + "".join(f"{c:>22}" for c in cells))
    return "\n".join(lines)


def engine_keys(by_engine: dict[str, dict[str, dict[str, Any]]]) -> dict[str, Any]:
    """The JSON line's per-engine keys: ``rtf_<mode>_by_engine`` of every mode that ran, and for the
    in-process loop ``cpu_rtf_inprocess_by_engine`` and ``inprocess_wall_ms_per_tick_by_engine``."""
    keys: dict[str, Any] = {
        f"rtf_{mode}_by_engine": {e: r.get("rtf") for e, r in runs.items()}
        for mode, runs in by_engine.items()
    }
    runs = by_engine.get("inprocess")
    if runs:
        keys["cpu_rtf_inprocess_by_engine"] = {e: r.get("cpu_rtf") for e, r in runs.items()}
        keys["inprocess_wall_ms_per_tick_by_engine"] = {e: r.get("wall_ms_per_tick") for e, r in runs.items()}
    return keys


def format_cpu_table(rows: dict[str, float], floor: dict[str, float] | None = None) -> str:
    """CPU ms per tick of each process, one row each, busiest first, the total last; with ``floor``
    (bringup's row is the floor's recorder), the middleware floor and what the process spends above it."""
    if floor is not None:
        floor = {("bringup" if k == "recorder" else k): v for k, v in floor.items()}
        floor.setdefault("total", round(sum(floor.values()), 3))
    lines = ["    CPU per tick (ms):" + ("" if floor is None else f"{'':13}mission   floor   above")]
    for name, ms in sorted(rows.items(), key=lambda kv: (kv[0] == "total", -kv[1])):
        row = f"      {name:<22} {ms:7.3f}"
        if floor is not None and name in floor:
            row += f" {floor[name]:7.3f} {ms - floor[name]:7.3f}"
        lines.append(row)
    return "\n".join(lines)


def _floor(ticks: int, domain: int) -> dict[str, Any] | None:
    """The graph's middleware floor on ``domain`` (None, reported, if it fails: the bench goes on)."""
    from bore_sim.lockstep_floor import run_floor

    try:
        return run_floor(ticks, recorder=True, domain_id=domain)
    except (RuntimeError, OSError, ValueError, subprocess.SubprocessError) as exc:
        print(f"  floor      failed: {exc}", flush=True)
        return None


def _invariant_violations(summary: dict[str, Any]) -> int:
    inv = summary.get("faults", {}).get("invariants", {})
    return sum(
        int(inv.get(k) or 0) for k in ("ticks_without_held_anchor", "missing_ticks", "nonfinite_joint_states")
    )


def fault_matrix(out: Path, cycles: list[str], timeout: float, domain: int) -> int:
    """Run the fault-free mission and each fault of FAULT_MATRIX alone; print the table."""
    out.mkdir(parents=True, exist_ok=True)
    rows: list[dict[str, Any]] = []
    base_adv: float | None = None
    cases = [("none", [])] + [
        (f, [a for spec in f.split(";") for a in ("--fault", spec)]) for f in FAULT_MATRIX
    ]
    for i, (name, args) in enumerate(cases):
        folder = out / f"case{i:02d}"
        print(f"bench: fault {i}/{len(cases) - 1}: {name} ...", flush=True)
        extra = [*cycles, *args]  # the default waits: short per tick, long for discovery
        r = run_mode("graph", folder, extra, timeout, domain)
        s = json.loads((folder / "summary.json").read_text()) if (folder / "summary.json").exists() else {}
        adv = s.get("advancement_mm")
        if name == "none":
            base_adv = adv
        f = s.get("faults", {})
        inv = f.get("invariants", {})
        events = f.get("events", [])
        # sim seconds from each kill to the resumed mission (bringup's summary, from the record)
        outage = [o["outage_sim_s"] for o in f.get("outages", [])]
        rows.append(
            {
                "fault": name,
                "exit_code": r["exit_code"],
                "reached_done": s.get("reached_done"),
                "violations": _invariant_violations(s) if s else None,
                "ticks_without_held_anchor": inv.get("ticks_without_held_anchor"),
                "missing_ticks": inv.get("missing_ticks"),
                "nonfinite_joint_states": inv.get("nonfinite_joint_states"),
                "rejected_commands": inv.get("rejected_commands"),
                "dropped_commands": inv.get("dropped_commands"),
                "command_timeout_ticks": inv.get("command_timeout_ticks"),
                "restarts": sum(f.get("restarts", {}).values()),
                "kills_not_reached": f.get("kills_not_reached"),
                "advancement_mm": adv,
                "vs_fault_free_pct": round(100.0 * (adv - base_adv) / base_adv, 2)
                if adv is not None and base_adv
                else None,
                "sim_time_s": s.get("sim_time_s"),
                "wall_time_s": s.get("mission_wall_time_s"),
                "first_event_sim_s": events[0]["sim_time_s"] if events else None,
                "outage_sim_s": outage,
            }
        )
        print("  " + json.dumps(rows[-1]), flush=True)
    (out / "fault_matrix.json").write_text(json.dumps(rows, indent=2) + "\n")
    print(
        "\n| fault | exit | DONE | violations | rejected / dropped / timed-out ticks "
        "| advancement mm | vs fault-free |"
    )
    print("|---|---|---|---|---|---|---|")
    for row in rows:
        print(
            f"| `{row['fault']}` | {row['exit_code']} | {row['reached_done']} | {row['violations']} | "
            f"{row['rejected_commands']} / {row['dropped_commands']} / {row['command_timeout_ticks']} | "
            f"{row['advancement_mm']} | {row['vs_fault_free_pct']} % |"
        )
    bad = [r for r in rows if r["exit_code"] != 0 or r["violations"] != 0]
    return 1 if bad else 0


#: the nodes a soak kills (the simulator stands in for the hardware and is never killed)
SOAK_NODES = (
    "gait_state_machine",
    "ehm_controller",
    "dpm_controller",
    "fam_controller",
    "bpm_controller",
    "bam_controller",
)
#: sim seconds of the 1-cycle default mission (approximate), and the least sim time between two kills
SOAK_CYCLE_SIM_S = 95.0
SOAK_MIN_GAP_S = 2.0


def soak_plan(kills: int, seed: int, cycles: int | None = None) -> tuple[int, list[str]]:
    """(cycles, kill faults): ``kills`` kills at seeded random sim times (at least SOAK_MIN_GAP_S
    apart, from 2 s on, all within the mission) of seeded random nodes of SOAK_NODES."""
    import math
    import random

    rng = random.Random(seed)
    if cycles is None:
        cycles = max(1, math.ceil(kills * 3.0 * SOAK_MIN_GAP_S / SOAK_CYCLE_SIM_S))
    span = cycles * SOAK_CYCLE_SIM_S - 5.0 - kills * SOAK_MIN_GAP_S
    if span <= 0.0:
        raise ValueError(f"--soak {kills}: too many kills for {cycles} cycles")
    # gaps of at least SOAK_MIN_GAP_S: sorted uniform points over the span, then shifted apart
    points = sorted(rng.uniform(0.0, span) for _ in range(kills))
    times = [2.0 + p + i * SOAK_MIN_GAP_S for i, p in enumerate(points)]
    return cycles, [f"kill:{rng.choice(SOAK_NODES)}@{t:.2f}" for t in times]


def _pid_alive(pid: int) -> bool:
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[1].split()[0] != "Z"
    except (OSError, IndexError):
        return False


def soak_report(summary: dict[str, Any]) -> dict[str, Any]:
    """The soak's figures from bringup's summary.json, and the leak checks after bringup exited."""
    from bore_bringup.shm import zombies

    faults = summary.get("faults", {})
    events = faults.get("events", [])
    rejoin = [e["rejoin_wall_s"] for e in events if e["event"] == "restarted" and "rejoin_wall_s" in e]
    died = [e.get("peak_rss_kb") or {} for e in events if e["event"] == "died"]
    growth: dict[str, float] = {}
    if len(died) >= 2:
        first, last = died[0], died[-1]
        growth = {
            n: round(last[n] / first[n], 3) for n in first if n in last and first[n] > 0 and last[n] > 0
        }
    pids = faults.get("node_pids", [])
    shm_seen = faults.get("shm_files", [])
    return {
        "violations": _invariant_violations(summary) if summary else None,
        "restarts": sum(faults.get("restarts", {}).values()),
        "max_rejoin_wall_s": max(rejoin) if rejoin else None,
        # kill to resumed mission, sim s (bringup's summary, from the record)
        "max_outage_sim_s": max((o["outage_sim_s"] for o in faults.get("outages", [])), default=None),
        "leaked_processes": sum(1 for pid in pids if _pid_alive(pid)),
        "leaked_shm": len(zombies(set(shm_seen) | set(faults.get("leaked_shm", [])))),
        "rss_growth": max(growth.values()) if growth else None,
        "rss_growth_by_node": growth,
        "kills_not_reached": faults.get("kills_not_reached"),
        "reached_done": summary.get("reached_done"),
        "sim_time_s": summary.get("sim_time_s"),
        "advancement_mm": summary.get("advancement_mm"),
        "removed_shm": len(faults.get("removed_shm", [])),
    }


def soak(out: Path, kills: int, seed: int, cycles: int | None, timeout: float, domain: int) -> int:
    cycles, plan = soak_plan(kills, seed, cycles)
    print(f"bench: soak of {kills} kills (seed {seed}), {cycles} cycles, ROS_DOMAIN_ID={domain}", flush=True)
    for f in plan:
        print(f"  {f}", flush=True)
    extra = ["--cycles", str(cycles), "--max-restarts", str(kills + 3)]
    for f in plan:
        extra += ["--fault", f]
    r = run_mode("graph", out / "soak", extra, timeout, domain)
    path = out / "soak" / "summary.json"
    summary = json.loads(path.read_text()) if path.exists() else {}
    line = soak_report(summary)
    line["exit_code"] = r["exit_code"]
    line["out"] = str((out / "soak").resolve())
    if r.get("error"):
        print(f"  bringup exit {r['exit_code']}: {r['error'][-1500:]}", flush=True)
    print(json.dumps(line), flush=True)
    leaks = line["leaked_processes"] or line["leaked_shm"]
    ok = r["exit_code"] == 0 and line["violations"] == 0 and not leaks
    return 0 if ok else 1


def _print_result(
    label: str, mode: str, r: dict[str, Any], results: dict[str, Any], floor_ticks: int, domain: int
) -> None:
    """One mode's row (and the graph's floor, the CPU or wall-time tables)."""
    if "rtf" not in r:
        print(f"  {label:<18} failed (exit {r['exit_code']}): {r.get('error', '')[-500:]}", flush=True)
        return
    ok = (r["rtf"] or 0) >= TARGETS[mode] and (r["rss_mb"] or 0) < RSS_LIMIT_MB
    print(
        f"  {label:<18} wall {r['wall_time_s']:8.2f} s  sim {r['sim_time_s']:8.2f} s  "
        f"rtf {r['rtf']:6.2f}x (target {TARGETS[mode]:g}x)  peak RSS {r['rss_mb']:7.1f} MB  "
        f"start-up {r.get('startup_wall_time_s') or 0:5.2f} s  advance {r['advancement_mm']} mm  "
        f"{'ok' if ok else 'MISSED'}",
        flush=True,
    )
    if mode == "graph" and floor_ticks and r.get("cpu_ms_per_tick") and "floor" not in results:
        floor = _floor(floor_ticks, domain)
        if floor is not None:
            results["floor"] = floor
            print(
                f"  {'floor':<18} {floor['wall_ms_per_tick']:.3f} ms per tick wall, rtf "
                f"{floor['real_time_factor']:.2f}x ({floor_ticks} ticks, lockstep_floor)",
                flush=True,
            )
    if r.get("cpu_ms_per_tick"):
        floor_cpu = results.get("floor", {}).get("cpu_ms_per_tick") if mode == "graph" else None
        print(format_cpu_table(r["cpu_ms_per_tick"], floor_cpu), flush=True)
    if r.get("wall_ms_per_tick"):
        parts = ", ".join(f"{k} {v:.3f}" for k, v in r["wall_ms_per_tick"].items())
        print(f"    wall per tick (ms): {parts}", flush=True)
    if r.get("cpu_rtf"):
        print(f"    on its own CPU time: rtf {r['cpu_rtf']:.2f}x (the others' share left out)", flush=True)


def main(argv: list[str] | None = None) -> int:
    from bore_bringup.inprocess import add_gait_option
    from bore_sim.engines import ENGINES

    p = argparse.ArgumentParser(prog="bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--out", type=Path, help="folder for the runs (default runs/bench-<timestamp>)")
    p.add_argument(
        "--modes", default=",".join(MODES), help="comma-separated subset of graph,composed,inprocess"
    )
    p.add_argument("--cycles", type=int, help="gait cycles (default and range: gains.yaml gait.cycles)")
    add_gait_option(p)
    p.add_argument(
        "--engine",
        choices=("both", *ENGINES),
        default="both",
        help="the plant's multibody engine: both back to back, PyBullet first, then side by side "
        "(default), or one of them",
    )
    p.add_argument("--timeout", type=float, default=3600.0, help="wall seconds per mode")
    p.add_argument("--domain-id", type=int, help="ROS_DOMAIN_ID of the runs (default: picked from the pid)")
    p.add_argument("--fault", action="append", default=[], metavar="SPEC", help="fault, as bringup's")
    p.add_argument("--fault-seed", type=int, help="as bringup's")
    p.add_argument("--restart", choices=("never", "on-failure"), help="as bringup's")
    p.add_argument("--command-timeout", type=float, help="as bringup's")
    p.add_argument(
        "--fault-matrix",
        action="store_true",
        help="the fault-free mission, then each fault of the fault table alone (graph mode); "
        "prints the table",
    )
    p.add_argument(
        "--soak",
        type=int,
        metavar="N",
        help="one mission with N SIGKILLs of random nodes at random times (seeded); ends with its JSON line",
    )
    p.add_argument("--soak-seed", type=int, default=0, help="seed of the soak's kills (default 0)")
    p.add_argument(
        "--floor-ticks",
        type=int,
        default=3000,
        metavar="N",
        help="after the graph mode, N ticks of its middleware floor (bore_sim.lockstep_floor) beside its "
        "CPU table (default 3000; 0: none)",
    )
    for name, what in (("robot", "robot and soil"), ("gains", "gains"), ("soil", "soil")):
        p.add_argument(f"--{name}-config", type=Path, metavar="FILE", help=f"{what} file, as bringup's")
    args = p.parse_args(argv)
    modes = [m for m in args.modes.split(",") if m]
    if args.floor_ticks < 0:
        print(f"bench: --floor-ticks {args.floor_ticks}: out of range, valid range [0, inf)", file=sys.stderr)
        return 2
    bad = [m for m in modes if m not in MODES]
    if bad:
        print(f"bench: unknown mode(s) {bad}; valid: {', '.join(MODES)}", file=sys.stderr)
        return 2
    out = args.out or Path("runs") / ("bench-" + datetime.datetime.now().strftime("%Y%m%d-%H%M%S"))
    if args.robot_config or args.gains_config or args.soil_config:
        from bore_bringup.config_files import prepare_config

        # Checked once, before any mode runs; the merged files reach all three modes (the in-process
        # loop has no such options) through the environment that child_environment() copies.
        env, problems = prepare_config(args.robot_config, args.gains_config, args.soil_config, out)
        if problems:
            print("bench: refusing to start, bad configuration:\n  " + "\n  ".join(problems), file=sys.stderr)
            return 2
        os.environ.update(env)
    out.mkdir(parents=True, exist_ok=True)
    extra = ["--cycles", str(args.cycles)] if args.cycles is not None else []
    if args.gait is not None:
        extra += ["--gait", args.gait]  # every mode sets gains.yaml gait.mode from it
    fault_args: list[str] = []
    for spec in args.fault:
        fault_args += ["--fault", spec]
    if args.fault_seed is not None:
        fault_args += ["--fault-seed", str(args.fault_seed)]
    if args.restart is not None:
        fault_args += ["--restart", args.restart]
    if args.command_timeout is not None:
        fault_args += ["--command-timeout", str(args.command_timeout)]
    if args.soak is not None:
        if not 1 <= args.soak <= 1000:
            print(f"bench: --soak {args.soak}: out of range, valid range [1, 1000]", file=sys.stderr)
            return 2
        domain = args.domain_id if args.domain_id is not None else 20 + os.getpid() % 80
        return soak(out, args.soak, args.soak_seed, args.cycles, args.timeout, domain)
    if args.fault_matrix:
        domain = args.domain_id if args.domain_id is not None else 20 + os.getpid() % 80
        cycles = ["--cycles", str(args.cycles if args.cycles is not None else 1)]
        return fault_matrix(out, cycles, args.timeout, domain)
    # A domain of its own (unless given): another graph on the machine must not mix with the runs.
    domain = args.domain_id if args.domain_id is not None else 20 + os.getpid() % 80
    results: dict[str, dict[str, Any]] = {}
    by_engine: dict[str, dict[str, dict[str, Any]]] = {}  # mode -> engine -> result
    engines = list(ENGINES) if args.engine == "both" else [args.engine]
    print(f"bench: ROS_DOMAIN_ID={domain}, runs in {out}", flush=True)
    for mode in modes:
        if mode == "inprocess" and args.fault:
            print("bench: inprocess skipped: fault injection needs the ROS graph (no messages to lose)")
            continue
        for engine in engines:
            label = f"{mode}:{engine}"
            print(f"bench: {label} ...", flush=True)
            folder = out / (mode if len(engines) == 1 else f"{mode}-{engine}")
            options = extra + (fault_args if mode != "inprocess" else [])
            r = run_mode(mode, folder, [*options, "--engine", engine], args.timeout, domain)
            r["engine"] = engine
            by_engine.setdefault(mode, {})[engine] = r
            results.setdefault(mode, r)  # the first engine's (PyBullet's with both): the keys as before
            _print_result(label, mode, r, results, args.floor_ticks, domain)

    def rtf(mode: str) -> float | None:
        return results.get(mode, {}).get("rtf")

    g, c, i = rtf("graph"), rtf("composed"), rtf("inprocess")
    floor = results.pop("floor", None)
    rss = [r.get("rss_mb") for r in results.values() if r.get("rss_mb") is not None]
    if len(engines) > 1 and by_engine:
        print(format_engine_table(by_engine), flush=True)
    line = {
        **engine_keys(by_engine),
        "rtf_graph": g,
        "rtf_composed": c,
        "rtf_inprocess": i,
        "graph_over_inprocess": round(i / g, 3) if g and i else None,
        "rss_mb": max(rss) if rss else None,
        "rss_mb_by_mode": {m: r.get("rss_mb") for m, r in results.items()},
        "wall_s_by_mode": {m: r.get("wall_time_s") for m, r in results.items()},
        "advancement_mm_by_mode": {m: r.get("advancement_mm") for m, r in results.items()},
        "cpu_ms_per_tick_graph": results.get("graph", {}).get("cpu_ms_per_tick"),
        "cpu_ms_per_tick_composed": results.get("composed", {}).get("cpu_ms_per_tick"),
        "rtf_floor": floor["real_time_factor"] if floor else None,
        "cpu_ms_per_tick_floor": floor["cpu_ms_per_tick"] if floor else None,
        "out": str(out.resolve()),
    }
    from bore_sim.contact_bench import contact_cost

    line["contact_cost"] = contact_cost()  # the wall contacts per tick, straight and curved bore
    (out / "bench.json").write_text(
        json.dumps({"results": results, "by_engine": by_engine, "floor": floor, "line": line}, indent=2)
        + "\n"
    )
    print(json.dumps(line), flush=True)
    everything = [r for runs in by_engine.values() for r in runs.values()]
    return 0 if all(r.get("reached_done") for r in everything) else 1


if __name__ == "__main__":
    sys.exit(main())
