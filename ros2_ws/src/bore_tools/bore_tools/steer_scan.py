"""A scan of open-loop head tilts (``inprocess --screws independent --steer PITCH,0``): per tilt, how the
mission ends (DONE, a jam, exit 2 refused before start), the radius it bored, the hull contacts.

``python -m bore_tools.steer_scan --tilts 2,4,6,7.5,8 --cycles 10 --out DIR [--jobs 2] [--reuse]`` runs one
in-process mission per tilt (each its own process, ``--jobs`` at a time), writes ``DIR/<tilt>/`` (the
mission's summary.json and bore_path.png), ``DIR/scan.json`` and ``DIR/steer_scan.png`` (the bored axes'
elevations, and the radius against the tilt beside the geometry's prediction).

The radius: the bored axis after its first stroke (the head's swing into its tilt) is fitted
with a parabola in the plane of the turn (:func:`bore_sim.dynamics.bore_path.parabola_radius`, the
summary's ``curvature_radius_m`` past the first stroke), beside the circle fitted to the whole axis.
"""

from __future__ import annotations

import argparse
import json
import math
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np
from bore_sim.dynamics.bore_path import parabola_radius


def run_tilt(tilt: float, cycles: int, out: Path, reuse: bool = False) -> dict[str, Any]:
    """One steered in-process mission at pitch ``tilt`` deg: its exit code and summary figures (``reuse``:
    a run already in ``out`` is read, not run again)."""
    out.mkdir(parents=True, exist_ok=True)
    summary_file = out / "summary.json"
    exit_file = out / "exit_code"
    if reuse and exit_file.exists():
        code, stderr = int(exit_file.read_text().split()[0]), (out / "stderr.txt").read_text()
    else:
        cmd = [
            *(sys.executable, "-m", "bore_bringup.inprocess", "--screws", "independent"),
            *("--steer", f"{tilt:g},0", "--cycles", str(cycles), "--plots", "--quiet", "--out", str(out)),
        ]
        done = subprocess.run(cmd, capture_output=True, text=True)
        code, stderr = done.returncode, done.stderr
        exit_file.write_text(f"{code}\n")
        (out / "stderr.txt").write_text(stderr)
    row: dict[str, Any] = {"tilt_deg": tilt, "exit": code}
    if code == 2 or not summary_file.exists():
        row["refused"] = stderr.strip().splitlines()[-1] if stderr.strip() else ""
        return row
    summary = json.loads(summary_file.read_text())
    steer = summary.get("steer", {})
    row.update(
        reached_done=summary.get("reached_done"),
        stopped_reason=summary.get("stopped_reason", ""),
        cycles_completed=summary.get("cycles_completed"),
        advancement_mm=summary.get("advancement_mm"),
        stroke_margin_mm=steer.get("stroke_margin_mm"),
        bore_pitch_deg=steer.get("bore_pitch_deg"),
        circle_radius_m=summary.get("curvature_radius_m"),
        body_wall_contact_ticks=summary.get("body_wall_contact_ticks"),
        anchor_held_every_tick=summary.get("anchor_held_every_tick"),
    )
    return row


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="steer_scan", description=__doc__.splitlines()[0])
    p.add_argument("--tilts", required=True, help="pitch tilts in deg, comma separated")
    p.add_argument("--cycles", type=int, default=10)
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--out", type=Path, required=True)
    p.add_argument("--reuse", action="store_true", help="read the tilts already run in --out, run the others")
    args = p.parse_args(argv)
    tilts = [float(t) for t in args.tilts.split(",") if t.strip()]
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        rows = list(pool.map(lambda t: run_tilt(t, args.cycles, args.out / f"{t:g}", args.reuse), tilts))
    from bore_control.config import load_robot_params
    from bore_control.steering import plan_steer, transient_radius

    robot = load_robot_params()
    axes = {}
    for row in rows:
        steer = plan_steer(robot, math.radians(row["tilt_deg"]), 0.0)
        row["body_turn_radius_m"] = round(transient_radius(robot, steer), 3)
        row["conforming_arc_radius_m"] = round(steer.predicted_radius, 3)
        summary_file = args.out / f"{row['tilt_deg']:g}" / "summary.json"
        if row["exit"] != 2 and summary_file.exists():
            bore = np.array(json.loads(summary_file.read_text())["bore_path"])
            axes[row["tilt_deg"]] = bore
            stroke = robot.dpm.stroke_max - robot.dpm.stroke_min - 2e-3 * row["stroke_margin_mm"]
            radius = parabola_radius(bore, skip=stroke)  # past the first stroke, the head's swing
            row["parabola_radius_m"] = None if math.isinf(radius) else round(radius, 3)
    (args.out / "scan.json").write_text(json.dumps({"cycles": args.cycles, "rows": rows}, indent=2) + "\n")
    plot_scan(rows, axes, args.out / "steer_scan.png", args.cycles)
    for row in rows:
        print(json.dumps(row))
    return 0


def plot_scan(rows: list[dict[str, Any]], axes: dict[float, np.ndarray], path: Path, cycles: int) -> Path:
    """The bored axes' elevations (mm) and the radius against the tilt (m, log scale)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (side, radius) = plt.subplots(1, 2, figsize=(12, 4.5))
    for tilt, bore in sorted(axes.items()):
        mm = (bore - bore[0]) * 1e3
        side.plot(mm[:, 0], mm[:, 2], label=f"{tilt:g} deg")
    side.set_xlabel("x along the start (mm)")
    side.set_ylabel("z of the bored axis (mm)")
    side.set_title(f"bored axis, {cycles} cycles")
    side.legend()
    side.grid(True, alpha=0.3)
    ran = [r for r in rows if r.get("parabola_radius_m")]
    if ran:
        t = [r["tilt_deg"] for r in ran]
        radius.semilogy(t, [r["parabola_radius_m"] for r in ran], "o-", label="bored (parabola fit)")
        every = [r["tilt_deg"] for r in rows]
        radius.semilogy(every, [r["body_turn_radius_m"] for r in rows], "s--", label="L_BB / (2 sin(beta/2))")
        radius.semilogy(every, [r["conforming_arc_radius_m"] for r in rows], "^:", label="(d + L) / alpha")
    for r in rows:
        if r["exit"] == 2:
            radius.axvline(r["tilt_deg"], color="tab:red", ls=":", label=f"{r['tilt_deg']:g} deg refused")
        elif r["exit"] == 6:
            radius.axvline(r["tilt_deg"], color="tab:orange", ls=":", label=f"{r['tilt_deg']:g} deg jam")
        elif r.get("body_wall_contact_ticks"):
            radius.axvline(
                r["tilt_deg"], color="tab:gray", ls="--", label=f"{r['tilt_deg']:g} deg: a hull on the wall"
            )
    radius.set_xlabel("head tilt (deg)")
    radius.set_ylabel("radius (m)")
    radius.set_title("radius against tilt")
    radius.legend(fontsize=8)
    radius.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


if __name__ == "__main__":
    sys.exit(main())
