"""The controller profiles: every departure of the controller and the gait from the paper is a switch
of gains.yaml (bore_control.config.SWITCHES) with its paper and improved value; ``--gait paper`` (the
packaged default, ``make run``) sets every switch to the paper's value, ``--gait load-aware`` to the
improved one, and the improved profile differs from the paper's only where docs/deviations.md says."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import pytest
import yaml
from bore_bringup.config_files import option_overrides, prepare_config
from bore_control.config import (
    PROFILES,
    SWITCHES,
    load_gains,
    load_robot_params,
    off_profile,
    profile_gains,
    profile_overrides,
    switch_values,
    with_overrides,
)
from bore_control.control_laws import AnchorControl
from bore_control.gait import GaitInputs, GaitState, GaitStateMachine

pytestmark = pytest.mark.unit

DEVIATIONS = Path(__file__).resolve().parents[1] / "docs" / "deviations.md"
ROBOT = load_robot_params()


def _effective_gains(tmp_path: Path, profile: str) -> tuple[dict[str, Any], str]:
    """The gains file a ``--gait PROFILE`` run writes into its run folder (bringup's write_config)."""
    env, problems = prepare_config(
        None, None, None, tmp_path / profile, gains_overrides=profile_overrides(profile)
    )
    assert problems == [] and env
    text = (tmp_path / profile / "config" / "gains.yaml").read_text()
    return yaml.safe_load(text), text


def _flat(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            out.update(_flat(value, f"{prefix}{key}."))
        else:
            out[f"{prefix}{key}"] = value
    return out


def _deviation_switches() -> set[str]:
    """The switches docs/deviations.md's table names (its "switch" column, in backquotes)."""
    rows = [line for line in DEVIATIONS.read_text().splitlines() if line.startswith("|")]
    header = [c.strip() for c in rows[0].strip("|").split("|")]
    column = header.index("switch")
    names: set[str] = set()
    for row in rows[2:]:
        cell = row.strip("|").split("|")[column]
        names.update(n for n in re.findall(r"`([a-z_]+\.[a-z_]+)", cell) if n in SWITCHES)
    return names


def test_the_packaged_file_is_the_paper_profile() -> None:
    gains = load_gains()
    assert gains.gait.mode == "paper" and off_profile(gains) == []
    assert switch_values(gains) == PROFILES["paper"]


def test_paper_profile_run_has_every_switch_at_the_papers_value(tmp_path: Path) -> None:
    data, text = _effective_gains(tmp_path, "paper")
    flat = _flat(data)
    assert flat["gait.mode"] == "paper"
    for key, (paper, _improved) in SWITCHES.items():
        assert flat[key] == paper, key
        assert f"{key} = {paper!r}" in text.splitlines()[2]  # the header names every switch too
    assert "controller profile paper:" in text


def test_improved_profile_differs_only_where_deviations_md_says(tmp_path: Path) -> None:
    paper = _flat(_effective_gains(tmp_path, "paper")[0])
    improved = _flat(_effective_gains(tmp_path, "load-aware")[0])
    differ = {k for k in paper if paper[k] != improved[k]}
    assert differ == {"gait.mode"} | _deviation_switches()
    assert _deviation_switches() == set(SWITCHES)  # every switch has its row
    for key, (_paper, value) in SWITCHES.items():
        assert improved[key] == value, key


def test_the_gait_option_sets_every_switch() -> None:
    changes = option_overrides("gains", gait="load-aware")
    gains = with_overrides(load_gains(), **changes)
    assert gains.gait.mode == "load-aware" and off_profile(gains) == []
    flipped = with_overrides(gains, anchor__law="per_pad")
    assert off_profile(flipped) == ["anchor.law"]


def test_paper_profile_runs_per_pad_pids_and_independent_pms() -> None:
    """The paper's controller: a force PID per pad; in ELONGATING_BPM the DPM on its own position loop
    at the motor's speed (no head hold) and propulsion on at once (no interlock)."""
    gains = load_gains()
    assert AnchorControl(ROBOT, gains, "fam").per_pad
    assert not AnchorControl(ROBOT, profile_gains(gains, "load-aware"), "fam").per_pad
    gait = GaitStateMachine(ROBOT, gains)
    inputs = GaitInputs()
    force = gains.gait.anchoring_force
    inputs.fam_force[:] = [force, force]
    inputs.bam_force[:] = [force, force]
    inputs.dpm_position = ROBOT.dpm.stroke_max  # at its drilling stroke
    inputs.drill_speed = 0.0  # the paper's feed does not wait for the drill's speed
    assert gait.start()[0]
    t = 0.0
    inputs.stamps[:] = [t] * 5
    out = gait.step(inputs, t)
    assert out.state == GaitState.DRILLING  # anchored at once: no dwell
    assert out.feed_rate == gains.gait.mission_feed_rate
    t += 0.01
    inputs.stamps[:] = [t] * 5
    out = gait.step(inputs, t)
    assert out.state == GaitState.ELONGATING_BPM
    assert (out.dpm, out.fam, out.bpm, out.bam) == (-1, -1, 1, 1)
    # The FAM still grips, yet the PMs move: the paper's table, no interlock.
    assert out.propulsion_enabled and not out.interlocked
    top = ROBOT.transmission.propulsion_motor_max_speed * ROBOT.transmission.propulsion_ratio
    assert out.feed_rate == pytest.approx(top)
