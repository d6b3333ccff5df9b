"""A sweep's files: one folder per point (its inputs, then its result), written atomically by the client
alone, and results.csv (and results.parquet) rebuilt from the folders."""

from __future__ import annotations

import contextlib
import csv
import json
import os
import time
import uuid
from pathlib import Path
from typing import Any

import yaml

from bore_tools.sweep.study import PLAN_COLUMNS, Point, Study, plot_columns

POINTS_SUBDIR = "points"
RESULT_FILES = ("summary.json", "error.json")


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
        + PLAN_COLUMNS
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
        tracking = s.get("tracking_error_mm") or {}
        for name in ("lateral_max", "lateral_rms", "vertical_max", "vertical_rms"):
            row[f"tracking_{name}_mm"] = tracking.get(name)
        estimate = s.get("estimate_error_mm") or {}
        row["estimate_position_error_mm"] = estimate.get("position")
        row["estimate_lateral_error_mm"] = estimate.get("lateral")
        row["estimate_sigma_lateral_mm"] = estimate.get("sigma_lateral")
        row["final_position_error_mm"] = s.get("final_position_error_mm")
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
