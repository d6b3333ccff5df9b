"""The figure of the slip study (docs/studies/slip.md): slip against anchoring force, one panel per
phase and anchor, one line per soil and friction coefficient, from a sweep's ``results.csv``.

``python -m bore_sim.mission.slip_study SWEEP_DIR [--out FIGURE.png]`` reads the rows of a sweep of
docs/studies/slip_force.yaml (or any sweep over ``gait.anchoring_force`` whose summaries hold the
advancement budget) and draws, for the phases where a gripping anchor loses advancement, the
irreversible slip and the pads' elastic yield. It also prints the rows as a Markdown table.
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

FORCE = "gait.anchoring_force"
# The phases where the gripping anchor carries the propulsion load, and the anchor that grips.
PANELS = (("ELONGATING_BPM", "bam"), ("CONTRACTING_BPM", "fam"), ("DRILLING", "bam"))


def _float(text: str | None) -> float:
    try:
        return float(text) if text not in (None, "") else math.nan
    except ValueError:
        return math.nan


def read_rows(sweep_dir: Path) -> list[dict[str, str]]:
    path = sweep_dir / "results.csv"
    if not path.exists():
        raise FileNotFoundError(f"{path}: no results.csv (run the sweep first)")
    with path.open() as fh:
        return list(csv.DictReader(fh))


SHORT = {"youngs_modulus_composite": "E* Pa", "friction_coefficient": "mu"}


def group_key(row: dict[str, str], others: list[str]) -> str:
    def value(text: str) -> str:
        return f"{_float(text):g}" if math.isfinite(_float(text)) else text

    return ", ".join(f"{SHORT.get(k.split('.')[-1], k.split('.')[-1])} {value(row[k])}" for k in others)


def plot(rows: list[dict[str, str]], out: Path) -> Path:
    if not rows or FORCE not in rows[0]:
        raise ValueError(f"the sweep has no column {FORCE!r}: it must sweep the anchoring force")
    # The keys that vary besides the force (a key with one value is the same for every line).
    others = [k for k in rows[0] if "." in k and k != FORCE and len({r[k] for r in rows}) > 1]
    fig, axes = plt.subplots(1, len(PANELS), figsize=(4.2 * len(PANELS), 4.2), sharey=True)
    series: dict[str, list[tuple[float, dict[str, str]]]] = defaultdict(list)
    for row in rows:
        if row.get("status") == "ok":
            series[group_key(row, others)].append((_float(row[FORCE]), row))
    for ax, (state, anchor) in zip(axes, PANELS, strict=True):
        for i, (label, pts) in enumerate(sorted(series.items())):
            pts.sort(key=lambda p: p[0])
            force = [p[0] for p in pts]
            slip = [_float(p[1].get(f"budget_slip_{state}_{anchor}_mm")) for p in pts]
            elastic = [_float(p[1].get(f"budget_elastic_{state}_{anchor}_mm")) for p in pts]
            colour = f"C{i % 10}"
            ax.plot(force, slip, "o-", color=colour, label=f"{label}: slip")
            ax.plot(force, elastic, "x--", color=colour, alpha=0.6, label=f"{label}: elastic")
        ax.set_title(f"{anchor.upper()} while {state.replace('_', ' ').lower()}", fontsize=10)
        ax.set_xlabel("anchoring force per pad, N")
        ax.axhline(0.0, color="k", lw=0.5)
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("advancement lost over the mission, mm")
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(4, len(labels)), fontsize=7, frameon=False)
    fig.tight_layout(rect=(0, 0.04 + 0.03 * math.ceil(len(labels) / 4), 1, 1))
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def markdown(rows: list[dict[str, str]]) -> str:
    others = [k for k in rows[0] if "." in k] if rows else []
    cols = [
        *others,
        "advancement_mm",
        "budget_slip_ELONGATING_BPM_bam_mm",
        "budget_elastic_ELONGATING_BPM_bam_mm",
        "budget_slip_CONTRACTING_BPM_fam_mm",
        "budget_elastic_CONTRACTING_BPM_fam_mm",
        "ticks_without_held_anchor",
        "stopped_reason",
    ]
    head = ["force" if c == FORCE else c.replace("budget_", "").replace("_mm", "") for c in cols]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(cols)]
    for row in rows:
        lines.append("| " + " | ".join(str(row.get(c, "")) for c in cols) + " |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="slip_study", description=__doc__.split("\n\n")[0])
    p.add_argument("sweep_dir", type=Path)
    p.add_argument("--out", type=Path, help="figure path (default SWEEP_DIR/slip_vs_force.png)")
    args = p.parse_args(argv)
    try:
        rows = read_rows(args.sweep_dir)
        path = plot(rows, args.out or args.sweep_dir / "slip_vs_force.png")
    except (FileNotFoundError, ValueError) as exc:
        print(f"slip_study: {exc}", file=sys.stderr)
        return 2
    print(markdown(rows))
    print(f"figure: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
