"""The acceptance grid: in-process missions, one parameter at a time around the default
plus the four corners of the feed x E* plane, each classified by how it ended.

``python -m bore_tools.acceptance --out DIR [--workers 2] [--cases FILE]`` reads the cases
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
:func:`bore_bringup.inprocess.run_mission` (``feed_rate``, ``youngs_modulus``, ``friction``,
``anchoring_force``).

``--gaits paper,load-aware`` runs every case with each gait (``DIR/<gait>/...``) and writes the
comparison ``DIR/gaits.md`` and ``DIR/gaits.png``: the load-aware gait must complete wherever the
paper's does and advance at least as far (exit 1 otherwise).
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


def run_case(
    case: dict[str, Any], cycles: int, max_sim_time: float, out: Path, gait: str | None = None
) -> dict[str, Any]:
    """One case: its row of the table (and its summary.json in ``out/<name>``); ``gait``: gait.mode."""
    from bore_bringup.inprocess import exit_code, run_mission
    from bore_bringup.summary import mission_summary
    from bore_description.params import ParameterError

    folder = out / case["name"]
    folder.mkdir(parents=True, exist_ok=True)
    done = folder / "row.json"
    if done.exists():  # a rerun (after an interrupted one) keeps the cases that finished
        return json.loads(done.read_text())
    options = {k: v for k, v in case.items() if k != "name"}
    row: dict[str, Any] = {"case": case["name"], **options}
    try:
        res = run_mission(max_sim_time=max_sim_time, cycles=cycles, gait_mode=gait, **options)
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
    summary["holds"] = res.holds or []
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
        exit=exit_code(res.reached_done, res.stopped, summary),
        advancement_mm=advancement,
        held=held,
        ticks_without_held_anchor=summary["ticks_without_held_anchor"],
        cycles=summary["cycles_completed"],
        sim_time_s=summary["sim_time_s"],
        reason=summary["stopped_reason"] or feed.get("message", ""),
        anchoring=summary.get("anchoring_force_n", {}),
        slip_max_mm=max(
            (v for per in summary["budget"]["slip_loss_mm"].values() for v in per.values()), default=0.0
        ),
    )
    done.write_text(json.dumps(row) + "\n")
    return row


def format_rows(rows: list[dict[str, Any]]) -> str:
    lines = [
        "| case | change | outcome | exit | advancement mm | held every tick | cycles | sim s "
        "| reason / feed |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        change = ", ".join(f"{k} {r[k]:g}" for k in OPTIONS if k in r) or "none"
        lines.append(
            f"| {r['case']} | {change} | {r['outcome']} | "
            f"{r.get('exit', 2 if r['outcome'] == 'refused' else '')} | "
            f"{r.get('advancement_mm', '')} | "
            f"{r.get('held', '')} | {r.get('cycles', '')} | {r.get('sim_time_s', '')} | "
            f"{r.get('reason', '')} |"
        )
    return "\n".join(lines) + "\n"


COMPLETE = ("DONE, held",)


def _cost(case: dict[str, Any]) -> float:
    """A rough relative mission time: drilling dominates (1 / feed), a low friction limits the feed."""
    return 1.0 / case.get("feed_rate", 2e-4) / max(min(case.get("friction", 0.5), 0.5), 0.1)


def compare_gaits(rows: dict[str, list[dict[str, Any]]], base: str, other: str) -> tuple[str, bool]:
    """The two gaits case by case (Markdown) and whether ``other`` completes wherever ``base`` does
    and advances at least as far."""
    lines = [
        f"| case | change | {base} | {other} | {base} mm | {other} mm | gain mm | "
        f"{other} mean / peak anchoring N | ok |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    ok_all = True
    by_name = {r["case"]: r for r in rows[other]}
    for a in rows[base]:
        b = by_name.get(a["case"], {})
        change = ", ".join(f"{k} {a[k]:g}" for k in OPTIONS if k in a) or "none"
        adv_a, adv_b = a.get("advancement_mm"), b.get("advancement_mm")
        ok = True
        if a["outcome"] in COMPLETE:
            ok = b.get("outcome") in COMPLETE and adv_b is not None and adv_b >= adv_a
        elif a["outcome"] == "refused":
            ok = b.get("outcome") != "FAIL"
        ok_all &= ok
        gain = f"{adv_b - adv_a:+.2f}" if adv_a is not None and adv_b is not None else ""
        force = b.get("anchoring", {})
        forces = f"{force.get('mean', '')} / {force.get('peak', '')}" if force else ""
        lines.append(
            f"| {a['case']} | {change} | {a['outcome']} | {b.get('outcome', 'missing')} | "
            f"{adv_a if adv_a is not None else ''} | {adv_b if adv_b is not None else ''} | {gain} | "
            f"{forces} | {'yes' if ok else 'NO'} |"
        )
    return "\n".join(lines) + "\n", ok_all


def plot_gaits(rows: dict[str, list[dict[str, Any]]], out: Path) -> Path:
    """Advancement per case, one bar per gait (refused cases: no bar, marked)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    gaits = list(rows)
    names = [r["case"] for r in rows[gaits[0]]]
    fig, ax = plt.subplots(figsize=(11, 4.2))
    width = 0.8 / len(gaits)
    for j, gait in enumerate(gaits):
        by_name = {r["case"]: r for r in rows[gait]}
        xs, ys = [], []
        for i, name in enumerate(names):
            r = by_name.get(name, {})
            if r.get("advancement_mm") is not None:
                xs.append(i + (j - (len(gaits) - 1) / 2) * width)
                ys.append(r["advancement_mm"])
            elif r.get("outcome") == "refused":
                ax.text(i, 1.0, "refused", rotation=90, ha="center", va="bottom", fontsize=7)
        ax.bar(xs, ys, width=width, label=gait)
    ax.axhline(57.0, color="k", lw=0.6, ls="--", label="57 mm")
    ax.set_xticks(range(len(names)))
    ax.set_xticklabels(names, rotation=45, ha="right", fontsize=8)
    ax.set_ylabel("advancement in 3 cycles, mm")
    ax.set_title("acceptance grid, both gaits (in-process)", fontsize=10)
    ax.legend(fontsize=8, loc="lower left")
    ax.grid(axis="y", alpha=0.3)
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="acceptance", description=__doc__.splitlines()[0])
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--cases", type=Path, default=DEFAULT_CASES)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--only", nargs="*", help="run only these cases (by name)")
    p.add_argument(
        "--gaits",
        help="comma-separated gait.mode values to run every case with (e.g. paper,load-aware: the "
        "comparison DIR/gaits.md and DIR/gaits.png); default: the gains file's gait",
    )
    args = p.parse_args(argv)
    cycles, max_sim_time, cases = load_cases(args.cases)
    if args.only:
        cases = [c for c in cases if c["name"] in args.only]
    gaits: list[str | None] = [g for g in args.gaits.split(",") if g] if args.gaits else [None]
    bad = [g for g in gaits if g not in (None, "paper", "load-aware")]
    if bad:
        raise SystemExit(f"acceptance: --gaits {args.gaits}: unknown gait(s) {bad}; valid paper, load-aware")
    args.out.mkdir(parents=True, exist_ok=True)
    all_rows: dict[str, list[dict[str, Any]]] = {}
    with ProcessPoolExecutor(max_workers=max(1, args.workers)) as pool:
        for gait in gaits:
            out = args.out / gait if gait is not None and len(gaits) > 1 else args.out
            out.mkdir(parents=True, exist_ok=True)
            # The long missions (slow feed, low friction: the feed is limited) last, so the others
            # are in early; the rows keep the cases file's order.
            order = sorted(range(len(cases)), key=lambda i: _cost(cases[i]))
            futures = {i: pool.submit(run_case, cases[i], cycles, max_sim_time, out, gait) for i in order}
            for i in order:
                print(json.dumps(futures[i].result()), flush=True)
            rows = [futures[i].result() for i in range(len(cases))]
            (out / "acceptance.json").write_text(json.dumps(rows, indent=2) + "\n")
            table = format_rows(rows)
            (out / "acceptance.md").write_text(table)
            print(table)
            all_rows[gait or "file"] = rows
    ok = all(r["outcome"] != "FAIL" for rows in all_rows.values() for r in rows)
    if len(gaits) > 1:
        table, ok_gaits = compare_gaits(all_rows, str(gaits[0]), str(gaits[1]))
        (args.out / "gaits.md").write_text(table)
        plot_gaits(all_rows, args.out / "gaits.png")
        print(table)
        ok = ok and ok_gaits
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
