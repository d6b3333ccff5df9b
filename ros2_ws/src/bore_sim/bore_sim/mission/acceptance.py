"""The acceptance grid of issue 12: in-process missions, one parameter at a time around the default
plus the four corners of the feed x E* plane, each classified by how it ended.

``python -m bore_sim.mission.acceptance --out DIR [--workers 2] [--cases FILE]`` reads the cases
(default: ``docs/studies/acceptance.yaml``, relative to the working directory: run it from the
repository root), runs
them, writes ``DIR/<case>/summary.json`` (or ``refused.txt``) and ``row.json``, ``DIR/acceptance.json`` and
the table ``DIR/acceptance.md``, and exits 0 when every case is acceptable (a rerun into the same DIR
keeps the cases with a ``row.json``):

- ``DONE, held``: DONE with the anchorage invariant held on every tick;
- ``refused``: the configuration was refused before anything started (the reason is kept);
- ``stopped, held``: the gait stopped in SAFE_HOLD with a named reason and an anchor held on every tick.

Anything else (a tick without a held anchor, the sim-time limit reached, backward advancement)
is ``FAIL``. The sweep command cannot express this design (it runs full products or random designs
and refuses a whole study when one point is refused), hence this runner. Cases file: a ``cycles``
and a ``cases`` list of mappings ``{name, <option>: value}``, the options those of
:func:`bore_sim.mission.inprocess.run_mission` (``feed_rate``, ``youngs_modulus``, ``friction``,
``anchoring_force``).
"""

from __future__ import annotations

import argparse
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

OPTIONS = ("feed_rate", "youngs_modulus", "friction", "anchoring_force")
DEFAULT_CASES = Path("docs/studies/acceptance.yaml")  # relative to the repository root


def load_cases(path: Path) -> tuple[int, float, list[dict[str, Any]]]:
    import yaml

    data = yaml.safe_load(path.read_text())
    problems = []
    cases = data.get("cases") if isinstance(data, dict) else None
    if not isinstance(cases, list) or not cases:
        raise SystemExit(f"{path}: expected a mapping with a non-empty cases: list")
    names = set()
    for i, case in enumerate(cases):
        if not isinstance(case, dict) or not isinstance(case.get("name"), str):
            problems.append(f"cases[{i}]: expected a mapping with a name")
            continue
        if case["name"] in names:
            problems.append(f"cases[{i}]: name {case['name']!r} repeated")
        names.add(case["name"])
        for key, value in case.items():
            if key != "name" and (key not in OPTIONS or not isinstance(value, (int, float))):
                problems.append(
                    f"cases[{i}] {case['name']}: {key} = {value!r}: valid keys {', '.join(OPTIONS)}"
                )
    if problems:
        raise SystemExit(f"{path}:\n  " + "\n  ".join(problems))
    return int(data.get("cycles", 3)), float(data.get("max_sim_time", 2000.0)), cases


def run_case(case: dict[str, Any], cycles: int, max_sim_time: float, out: Path) -> dict[str, Any]:
    """One case: its row of the table (and its summary.json in ``out/<name>``)."""
    from bore_control.config import ParameterError

    from bore_sim.mission.inprocess import run_mission
    from bore_sim.mission.summary import mission_summary

    folder = out / case["name"]
    folder.mkdir(parents=True, exist_ok=True)
    done = folder / "row.json"
    if done.exists():  # a rerun (after an interrupted one) keeps the cases that finished
        return json.loads(done.read_text())
    options = {k: v for k, v in case.items() if k != "name"}
    row: dict[str, Any] = {"case": case["name"], **options}
    try:
        res = run_mission(max_sim_time=max_sim_time, cycles=cycles, **options)
    except ParameterError as exc:
        (folder / "refused.txt").write_text(str(exc) + "\n")
        row.update(outcome="refused", reason="; ".join(exc.problems))
        done.write_text(json.dumps(row) + "\n")
        return row
    robot, gains = res.parameters
    summary = mission_summary(
        res.record, robot, gains, cycles_target=cycles, stopped_reason=res.stopped_reason
    )
    summary["wall_time_s"] = round(res.wall_time_s, 3)
    (folder / "summary.json").write_text(json.dumps(summary, indent=2) + "\n")
    held = bool(summary["anchor_held_every_tick"])
    advancement = summary["advancement_mm"]
    if res.reached_done and held and advancement >= 0:
        outcome = "DONE, held"
    elif res.stopped and held and advancement >= 0:
        outcome = "stopped, held"
    else:
        outcome = "FAIL"
    feed = summary.get("feed", {})
    row.update(
        outcome=outcome,
        advancement_mm=advancement,
        held=held,
        ticks_without_held_anchor=summary["ticks_without_held_anchor"],
        cycles=summary["cycles_completed"],
        sim_time_s=summary["sim_time_s"],
        reason=summary["stopped_reason"] or feed.get("message", ""),
    )
    done.write_text(json.dumps(row) + "\n")
    return row


def format_rows(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| case | change | outcome | advancement mm | held every tick | cycles | sim s | reason / feed |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        change = ", ".join(f"{k} {r[k]:g}" for k in OPTIONS if k in r) or "none"
        lines.append(
            f"| {r['case']} | {change} | {r['outcome']} | {r.get('advancement_mm', '')} | "
            f"{r.get('held', '')} | {r.get('cycles', '')} | {r.get('sim_time_s', '')} | "
            f"{r.get('reason', '')} |"
        )
    return "\n".join(lines) + "\n"


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="acceptance", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--cases", type=Path, default=DEFAULT_CASES)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--only", nargs="*", help="run only these cases (by name)")
    args = p.parse_args(argv)
    cycles, max_sim_time, cases = load_cases(args.cases)
    if args.only:
        cases = [c for c in cases if c["name"] in args.only]
    args.out.mkdir(parents=True, exist_ok=True)
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        futures = [pool.submit(run_case, c, cycles, max_sim_time, args.out) for c in cases]
        rows = []
        for f in futures:
            rows.append(f.result())
            print(json.dumps(rows[-1]), flush=True)
    (args.out / "acceptance.json").write_text(json.dumps(rows, indent=2) + "\n")
    table = format_rows(rows)
    (args.out / "acceptance.md").write_text(table)
    print(table)
    return 0 if all(r["outcome"] != "FAIL" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
