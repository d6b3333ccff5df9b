"""A sweep's figures: each chosen result column against each swept key."""

from __future__ import annotations

import math
import os
import uuid
from pathlib import Path
from typing import Any

from bore_tools.sweep.study import Study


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
