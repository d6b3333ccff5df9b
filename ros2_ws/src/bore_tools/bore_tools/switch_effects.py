"""Each departure from the paper, measured on the default mission.

``python -m bore_tools.switch_effects --out DIR`` runs the in-process mission (deterministic)
with the ``paper`` profile, the ``load-aware`` profile, and the paper profile with one switch of
:data:`bore_control.config.SWITCHES` at a time flipped to its improved value; writes each run's
``summary.json`` into ``DIR/<name>/`` and the table ``DIR/switch_effects.md`` (advancement and its
change against the paper profile, in mm): the "effect" column of docs/deviations.md.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any


def runs(only: list[str] | None = None) -> list[tuple[str, dict[str, Any]]]:
    """(name, gains overrides) of every run: the two profiles, then one flipped switch each."""
    from bore_control.config import SWITCHES, profile_overrides

    paper = profile_overrides("paper")
    out = [("paper", paper), ("load-aware", profile_overrides("load-aware"))]
    for key, (_, improved) in SWITCHES.items():
        out.append((key, {**paper, key.replace(".", "__"): improved}))
    return [r for r in out if only is None or r[0] in only]


def run_one(name: str, overrides: dict[str, Any], out: Path, cycles: int | None) -> dict[str, Any]:
    from bore_bringup.inprocess import exit_code, run_mission
    from bore_bringup.summary import mission_summary
    from bore_control.config import load_gains, load_robot_params, with_overrides
    from bore_sim.plant import load_plant_params

    robot = load_robot_params()
    plant = load_plant_params(robot=robot)
    gains = with_overrides(load_gains(), **overrides)
    res = run_mission(robot=robot, gains=gains, plant=plant, cycles=cycles)
    robot, gains = res.parameters
    summary = mission_summary(res.record, robot, gains, plant, stopped_reason=res.stopped_reason)
    summary["exit_code"] = exit_code(res.reached_done, res.stopped, summary)
    summary["holds"] = res.holds or []
    folder = out / name.replace(".", "_")
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    return summary


def table(results: dict[str, dict[str, Any]]) -> str:
    base = results.get("paper", {}).get("advancement_mm")
    lines = [
        "| run | exit | cycles | advancement mm | change vs paper mm | ticks without held anchor | reason |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, s in results.items():
        adv = s.get("advancement_mm")
        delta = "" if adv is None or base is None or name == "paper" else f"{adv - base:+.2f}"
        lines.append(
            f"| {name} | {s.get('exit_code')} | {s.get('cycles_completed')} | "
            f"{'' if adv is None else f'{adv:.2f}'} | {delta} | {s.get('ticks_without_held_anchor')} | "
            f"{s.get('stopped_reason', '')} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="switch_effects", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--cycles", type=int, help="default: gains.yaml gait.cycles (3)")
    p.add_argument("--only", help="comma-separated run names (paper, load-aware, a switch's dotted key)")
    args = p.parse_args(argv)
    only = args.only.split(",") if args.only else None
    results: dict[str, dict[str, Any]] = {}
    for name, overrides in runs(only):
        results[name] = run_one(name, overrides, args.out, args.cycles)
        print(
            f"{name}: exit {results[name]['exit_code']}, {results[name].get('advancement_mm')} mm", flush=True
        )
    text = table(results)
    (args.out / "switch_effects.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
