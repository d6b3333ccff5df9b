"""The mission video: a side view of the modules in the tunnel with the pad forces and the gait state,
and, given the bored axis, the bore seen from above and from the side.

Rendered without a display (matplotlib Agg) from the mission record (:mod:`bore_sim.mission.record`):
``mission.mp4`` through imageio-ffmpeg where it is installed, else ``mission.gif`` (Pillow, which
matplotlib brings). ``speed`` sim seconds per video second; one frame per ``speed / fps`` sim s.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from bore_sim.mission.record import ANCHORS, STATE_NAMES, MissionRecord

MODULE_ORDER = ("bam", "bpm", "fam", "dpm", "ehm")  # back to front


def frame_ticks(record: MissionRecord, fps: float, speed: float) -> np.ndarray:
    """Indices into the record of the frames (the first and the last tick included)."""
    if record.n == 0:
        return np.zeros(0, dtype=int)
    step = max(1, round(speed / fps / record.dt))
    idx = np.arange(0, record.n, step)
    if idx[-1] != record.n - 1:
        idx = np.append(idx, record.n - 1)
    return idx


def _bore_views(fig: Any, grid: Any, bore: np.ndarray) -> list[tuple]:
    """The bore from above (x, y) and from the side (x, z), mm, beside each other in the grid's middle
    row: the whole mission's axis faint (fixed limits), the bore up to the face drawn per frame."""
    mm = bore * 1e3
    views = []
    for col, (across, title, label) in enumerate(
        ((1, "bore from above", "y (mm)"), (2, "bore from the side", "z (mm)"))
    ):
        a = fig.add_subplot(grid[1, col])
        a.plot(mm[:, 0], mm[:, across], color="0.85", lw=1)
        (line,) = a.plot(mm[:1, 0], mm[:1, across], color="tab:red", lw=1.5)
        (dot,) = a.plot(mm[:1, 0], mm[:1, across], "o", color="#7a5230", ms=4)
        span = max(2.0, float(np.ptp(mm[:, across])))
        mid = 0.5 * (float(mm[:, across].max()) + float(mm[:, across].min()))
        a.set_ylim(mid - 0.7 * span, mid + 0.7 * span)
        a.set_xlim(float(mm[0, 0]) - 1.0, float(mm[:, 0].max()) + 1.0)
        a.set_title(title, fontsize=9, loc="left")
        a.set_xlabel("x (mm)", fontsize=8)
        a.set_ylabel(label, fontsize=8)
        a.tick_params(labelsize=7)
        a.grid(True, alpha=0.3)
        views.append((mm[:, 0], line, dot, mm, across))
    return views


def render_video(
    record: MissionRecord,
    out_dir: Path,
    fps: float = 10.0,
    speed: float = 25.0,
    force_gif: bool = False,
    bore: np.ndarray | None = None,
) -> tuple[Path, int]:
    """Write the video into ``out_dir``; returns its path and frame count.

    ``bore``: the bored axis at the mission's end ((n, 3) m, tunnel frame: /bore/path, summary.json's
    ``bore_path``); with it the video shows the bore from above and from the side (mm across, so a
    bore's curve of a few mm shows), growing with the face: a section is cut once and never moves, so
    the bore at a frame is the end's axis up to that frame's face."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    idx = frame_ticks(record, fps, speed)
    t = record.time
    pos = record.positions
    if bore is None or len(bore) < 2:
        fig, (ax, axf) = plt.subplots(2, 1, figsize=(8, 4.5), dpi=80, gridspec_kw={"height_ratios": [1.3, 1]})
        bore_views: list = []
    else:
        fig = plt.figure(figsize=(8, 6.3), dpi=80)
        grid = fig.add_gridspec(3, 2, height_ratios=[1.3, 1.0, 1.0])
        ax, axf = fig.add_subplot(grid[0, :]), fig.add_subplot(grid[2, :])
        bore_views = _bore_views(fig, grid, np.asarray(bore, dtype=float))
    x_lo = float(min(pos["bam"].min(), pos["face"].min())) - 0.12
    x_hi = float(pos["face"].max()) + 0.06
    ax.set_xlim(x_lo, x_hi)
    ax.set_ylim(-1.0, 1.0)
    ax.set_yticks([])
    ax.set_xlabel("axial position (m)")
    face_line = ax.axvline(pos["face"][0], color="#7a5230", lw=4)
    ax.axhspan(-1.0, -0.8, color="#c9b79c")
    ax.axhspan(0.8, 1.0, color="#c9b79c")
    bars = {
        m: ax.barh(0.0, 0.06, left=pos[m][0] - 0.03, height=1.1, color="#b5b8c4", ec="k")[0]
        for m in MODULE_ORDER
    }
    labels = {
        m: ax.text(pos[m][0], 0.0, m.upper(), ha="center", va="center", fontsize=8) for m in MODULE_ORDER
    }
    pads = {m: ax.barh([0.7, -0.7], 0.04, left=pos[m][0] - 0.02, height=0.15, color="0.2") for m in ANCHORS}
    title = ax.set_title("t = 0.0 s   gait", fontsize=10, loc="left")  # room for it in tight_layout
    forces = {m: record.anchors[m].normal_force.sum(axis=1) for m in ANCHORS}
    fmax = max(1.0, max(float(f.max()) for f in forces.values()))
    for m, f in forces.items():
        axf.plot(t, f, lw=1, label=f"{m.upper()} pad normal force (both pads)")
    axf.set_xlim(t[0], t[-1] if record.n > 1 else t[0] + 1.0)
    axf.set_ylim(0, 1.1 * fmax)
    axf.set_xlabel("sim time (s)")
    axf.set_ylabel("N")
    axf.legend(fontsize=7, loc="upper right")
    cursor = axf.axvline(t[0], color="k", lw=0.8)
    fig.tight_layout()
    # Blitting: the axes, ticks, legend and force curves are drawn once; each frame restores that
    # background and draws only what moves (a full redraw per frame cost ~0.1 s, mostly tick text).
    moving = [*bars.values(), *labels.values(), *(bar for m in ANCHORS for bar in pads[m]), face_line]
    moving += [cursor, title]
    moving += [artist for _face_x, line, dot, _axis, _across in bore_views for artist in (line, dot)]
    for artist in moving:
        artist.set_animated(True)
    fig.canvas.draw()
    background = fig.canvas.copy_from_bbox(fig.bbox)
    frames = []
    for i in idx:
        for m in MODULE_ORDER:
            bars[m].set_x(pos[m][i] - 0.03)
            labels[m].set_x(pos[m][i])
        for m in ANCHORS:
            load = float(forces[m][i]) / fmax
            for bar in pads[m]:
                bar.set_x(pos[m][i] - 0.02)
                bar.set_color((0.2 + 0.7 * load, 0.2, 0.2))  # redder: harder on the wall
        face_line.set_xdata([pos["face"][i]] * 2)
        for axis, line, dot, bore_mm, across in bore_views:
            cut = bore_mm[axis <= pos["face"][i] * 1e3 + 1e-6]
            line.set_data(cut[:, 0], cut[:, across])
            dot.set_data(cut[-1:, 0], cut[-1:, across])
        cursor.set_xdata([t[i]] * 2)
        state = STATE_NAMES.get(int(record.state[i]), str(int(record.state[i])))
        title.set_text(f"t = {t[i]:6.1f} s   gait {state}   cycle {int(record.cycle[i])}")
        fig.canvas.restore_region(background)
        for artist in moving:
            artist.axes.draw_artist(artist)
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    out_dir.mkdir(parents=True, exist_ok=True)
    try:
        if force_gif:
            raise ImportError
        import imageio_ffmpeg

        path = out_dir / "mission.mp4"
        h, w = frames[0].shape[:2]
        writer = imageio_ffmpeg.write_frames(str(path), (w, h), fps=fps, macro_block_size=1)
        writer.send(None)
        for f in frames:
            writer.send(np.ascontiguousarray(f))
        writer.close()
    except ImportError:
        from PIL import Image

        path = out_dir / "mission.gif"
        images = [Image.fromarray(f).quantize(colors=64) for f in frames]
        images[0].save(path, save_all=True, append_images=images[1:], duration=round(1000 / fps), loop=0)
    return path, len(frames)
