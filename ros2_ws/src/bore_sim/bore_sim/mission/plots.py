"""PNG figures of a mission, laid out like the paper's Unity figures (Sec. V). Pure: matplotlib.

- ``module_positions.png``: module positions over time. As in the paper, the distances between
  the modules are replaced by a fixed 5 mm offset, so the propagation itself is visible;
- ``anchors.png``: pad displacement, reference (commanded) velocity and normal force of both
  anchors (FAM, BAM; right and left pad);
- ``propulsion.png``: PM displacement and velocity (DPM, BPM);
- ``drill.png`` (beyond the paper's figures): the bit's speed and its commanded speed, the face
  (feed) force and the cutting torque of the excavation head.

Every figure shades the gait states in the background.
"""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from bore_sim.mission.record import MODULES, STATE_NAMES, MissionRecord

MODULE_OFFSET_M = 0.005  # the paper's fixed 5 mm between modules
STATE_COLOURS = {
    "ENGAGING": "#dddddd",
    "DRILLING": "#fde2b5",
    "ELONGATING_BPM": "#c9efc9",
    "LOCKING_FAM": "#d6e6f7",
    "CONTRACTING_BPM": "#f6c9c9",
    "LOCKING_BAM": "#e6d9f2",
    "SAFE_HOLD": "#ff9999",
}


def _shade_states(ax: plt.Axes, rec: MissionRecord) -> None:
    t = rec.time
    if t.size == 0:
        return
    change = np.flatnonzero(np.diff(rec.state)) + 1
    starts = np.concatenate(([0], change))
    stops = np.concatenate((change, [t.size - 1]))
    for a, b in zip(starts, stops, strict=True):
        colour = STATE_COLOURS.get(STATE_NAMES.get(int(rec.state[a]), ""))
        if colour:
            ax.axvspan(t[a], t[b], color=colour, lw=0, zorder=0)


def _legend_states(fig: plt.Figure, rec: MissionRecord) -> None:
    seen = {STATE_NAMES.get(int(s), "") for s in np.unique(rec.state)}
    handles = [
        matplotlib.patches.Patch(color=c, label=n.replace("_", " ").lower())
        for n, c in STATE_COLOURS.items()
        if n in seen
    ]
    if handles:
        fig.legend(handles=handles, loc="lower center", ncol=len(handles), fontsize=7, frameon=False)


def _save_with_states(fig: plt.Figure, rec: MissionRecord, path: Path, legend_height: float) -> None:
    """The states' legend in the bottom ``legend_height`` (figure fraction), then save and close."""
    _legend_states(fig, rec)
    fig.tight_layout(rect=(0, legend_height, 1, 1))
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_module_positions(rec: MissionRecord, path: Path) -> None:
    t = rec.time
    fig, ax = plt.subplots(figsize=(9, 5))
    _shade_states(ax, rec)
    # Front to back: EHM on top. Each module: its displacement from its own start + i * 5 mm.
    for i, m in enumerate(MODULES):
        x = rec.positions[m]
        x0 = x[np.isfinite(x)][0] if np.isfinite(x).any() else 0.0
        offset = (len(MODULES) - 1 - i) * MODULE_OFFSET_M
        ax.plot(t, (x - x0 + offset) * 1e3, lw=1.2, label=m.upper())
    ax.set_xlabel("time [s]")
    ax.set_ylabel("position [mm]")
    ax.set_title(
        "Module positions (displacement from start; modules stacked 5 mm apart instead of their real "
        "spacing, as in the paper)",
        fontsize=9,
    )
    ax.legend(loc="upper left", fontsize=8)
    ax.grid(alpha=0.3)
    _save_with_states(fig, rec, path, 0.05)


def plot_anchors(rec: MissionRecord, path: Path) -> None:
    t = rec.time
    fig, axes = plt.subplots(3, 1, figsize=(9, 8), sharex=True)
    styles = {("fam", 0): "C0-", ("fam", 1): "C0--", ("bam", 0): "C3-", ("bam", 1): "C3--"}
    pads = ("right", "left")
    for ax in axes:
        _shade_states(ax, rec)
    for (m, i), style in styles.items():
        a = rec.anchors[m]
        label = f"{m.upper()} {pads[i]}"
        axes[0].plot(t, a.pad_position[:, i] * 1e3, style, lw=1.0, label=label)
        axes[1].plot(t, a.command_velocity[:, i] * 1e3, style, lw=1.0, label=label)
        axes[2].plot(t, a.normal_force[:, i], style, lw=1.0, label=label)
    axes[0].axhline(15.0, color="k", lw=0.6, ls=":")
    axes[0].set_ylabel("pad displacement q [mm]")
    axes[1].set_ylabel("reference velocity [mm/s]")
    axes[2].set_ylabel("normal force [N]")
    axes[2].set_xlabel("time [s]")
    axes[0].set_title(
        "Pad displacement, reference velocity and normal force of the anchors "
        "(dotted: wall contact at 15 mm)",
        fontsize=9,
    )
    axes[0].legend(loc="upper right", fontsize=7, ncol=4)
    for ax in axes:
        ax.grid(alpha=0.3)
    _save_with_states(fig, rec, path, 0.04)


def plot_propulsion(rec: MissionRecord, path: Path) -> None:
    t = rec.time
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for ax in axes:
        _shade_states(ax, rec)
    for m, style in (("dpm", "C2-"), ("bpm", "C1-")):
        p = rec.propulsion[m]
        axes[0].plot(t, p.position * 1e3, style, lw=1.0, label=m.upper())
        axes[1].plot(t, p.velocity * 1e3, style, lw=1.0, label=m.upper())
    axes[0].set_ylabel("joint displacement [mm]")
    axes[1].set_ylabel("velocity [mm/s]")
    axes[1].set_xlabel("time [s]")
    axes[0].set_title("Joint displacement and velocity of the propulsion modules", fontsize=9)
    axes[0].legend(loc="upper right", fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    _save_with_states(fig, rec, path, 0.05)


def plot_drill(rec: MissionRecord, path: Path) -> None:
    t = rec.time
    d = rec.drill
    fig, axes = plt.subplots(3, 1, figsize=(9, 7), sharex=True)
    for ax in axes:
        _shade_states(ax, rec)
    axes[0].plot(t, d.command_velocity, "k--", lw=0.8, label="commanded")
    axes[0].plot(t, d.speed, "C4-", lw=1.0, label="bit")
    axes[1].plot(t, d.feed_force, "C4-", lw=1.0)
    axes[2].plot(t, d.cutting_torque, "C4-", lw=1.0)
    axes[0].set_ylabel("bit speed [rad/s]")
    axes[1].set_ylabel("face force [N]")
    axes[2].set_ylabel("cutting torque [N m]")
    axes[2].set_xlabel("time [s]")
    axes[0].set_title(
        "Excavation head: bit speed (and the EHM controller's command), face force, cutting torque",
        fontsize=9,
    )
    axes[0].legend(loc="upper right", fontsize=8)
    for ax in axes:
        ax.grid(alpha=0.3)
    _save_with_states(fig, rec, path, 0.04)


#: The figures of :func:`plot_all`, in order.
FIGURES = ("module_positions.png", "anchors.png", "propulsion.png", "drill.png")


def plot_all(rec: MissionRecord, out_dir: str | Path) -> list[Path]:
    """Write the figures of :data:`FIGURES` into ``out_dir``; returns their paths."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = [out / name for name in FIGURES]
    plots = (plot_module_positions, plot_anchors, plot_propulsion, plot_drill)
    for plot, path in zip(plots, paths, strict=True):
        plot(rec, path)
    return paths


def plot_slip_mechanism(
    rec: MissionRecord,
    path: Path,
    friction_coefficient: float,
    cycle: int = 0,
    pitch: dict[str, list[float]] | None = None,
) -> None:
    """One cycle's ELONGATING_BPM and CONTRACTING_BPM, where the gripping anchor slips: the two
    propulsion strokes (the DPM retracts while the BPM elongates, so the head stays at the face),
    the face force, the pad normal forces and the friction use |F_t| / (mu F_n) of each pad of the
    gripping anchor, the modules' pitch (``pitch``: module -> rad per tick of ``rec``, if given)
    and the anchor base's axial motion."""
    sel = np.flatnonzero((rec.cycle == cycle) & np.isin(rec.state, (3, 4, 5)))
    if sel.size == 0:
        return
    sel = np.arange(sel[0], sel[-1] + 1)
    t = rec.time[sel] - rec.time[sel[0]]
    rows = 6 if pitch else 5
    fig, axes = plt.subplots(rows, 1, figsize=(8.0, 2.2 * rows + 1.0), sharex=True)
    ax = axes[0]
    ax.plot(t, rec.propulsion["bpm"].position[sel] * 1e3, label="BPM stroke")
    ax.plot(t, rec.propulsion["dpm"].position[sel] * 1e3, label="DPM stroke")
    ax.set_ylabel("stroke, mm")
    ax.legend(fontsize=8)
    ax = axes[1]
    ax.plot(t, rec.drill.feed_force[sel], color="k")
    ax.set_ylabel("face force, N")
    ax = axes[2]
    for anchor in ("bam", "fam"):
        fn = rec.anchors[anchor].normal_force[sel]
        grip = (rec.activation[anchor][sel] > 0)[:, None] & np.ones((1, 2), bool)
        for i, pad in enumerate(("right", "left")):
            ax.plot(t, np.where(grip, fn, np.nan)[:, i], label=f"{anchor.upper()} {pad} pad")
    ax.set_ylabel("pad normal force, N")
    ax.legend(fontsize=8, ncol=2)
    ax = axes[3]
    for anchor, state in (("bam", 3), ("fam", 5)):
        track = rec.anchors[anchor]
        fn = np.maximum(track.normal_force[sel], 1e-9)
        use = np.abs(track.axial_friction[sel]) / (friction_coefficient * fn)
        grip = (rec.state[sel] == state)[:, None] & np.ones((1, 2), bool)
        use = np.where(grip, use, np.nan)
        for i, pad in enumerate(("right", "left")):
            ax.plot(t, use[:, i], label=f"{anchor.upper()} {pad} pad")
    ax.axhline(1.0, color="r", lw=0.8, ls="--")
    ax.set_ylabel("friction use |F_t|/(mu F_n)")
    ax.set_ylim(0.0, 1.1)
    ax.legend(fontsize=8, ncol=2)
    if pitch:
        ax = axes[4]
        for m in ("ehm", "dpm", "fam", "bpm", "bam"):
            p = np.asarray(pitch[m], dtype=float)
            if p.size >= sel[-1] + 1:
                ax.plot(t, p[sel] * 1e3, label=m.upper())
        ax.set_ylabel("body pitch, mrad")
        ax.legend(fontsize=8, ncol=5)
    ax = axes[-1]
    for anchor in ("bam", "fam"):
        x = rec.anchors[anchor].axial_position[sel]
        ax.plot(t, (x - x[0]) * 1e3, label=f"{anchor.upper()} base")
    ax.set_ylabel("axial motion, mm")
    ax.set_xlabel(f"time from the start of ELONGATING_BPM, cycle {cycle + 1}, s")
    ax.legend(fontsize=8)
    state = rec.state[sel]
    change = np.flatnonzero(np.diff(state)) + 1
    for a, b in zip(np.concatenate(([0], change)), np.concatenate((change, [t.size - 1])), strict=True):
        colour = STATE_COLOURS.get(STATE_NAMES.get(int(state[a]), ""))
        for axis in axes:
            axis.axvspan(t[a], t[b], color=colour, lw=0, zorder=0)
    fig.suptitle("Where the gripping anchor slips: strokes, face force, pad forces, friction use, attitude")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
