"""The set-up's products: env.sh (loopback discovery, a working shell from nothing), the bootstrapper
re-exec skipped, and the early check for missing system tools."""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

pytestmark = pytest.mark.unit

REPO = Path(__file__).resolve().parents[1]
ENV_SH = REPO / "env.sh"


def in_clean_shell(script: str, **extra: str) -> subprocess.CompletedProcess[str]:
    """Run ``script`` in bash with env.sh sourced, starting from a minimal environment."""
    env = {"HOME": os.environ.get("HOME", "/root"), "PATH": "/usr/local/bin:/usr/bin:/bin", **extra}
    return subprocess.run(
        ["bash", "-c", f". '{ENV_SH}' && {script}"],
        env=env,
        capture_output=True,
        text=True,
        timeout=120,
        cwd=REPO,
    )


def test_env_sh_exists() -> None:
    assert ENV_SH.is_file(), "run `make setup` first"


@pytest.mark.mission
def test_env_sh_sets_localhost_discovery() -> None:
    out = in_clean_shell('echo "$ROS_AUTOMATIC_DISCOVERY_RANGE"')
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "LOCALHOST"


@pytest.mark.mission
def test_env_sh_keeps_the_users_discovery_range() -> None:
    out = in_clean_shell('echo "$ROS_AUTOMATIC_DISCOVERY_RANGE"', ROS_AUTOMATIC_DISCOVERY_RANGE="OFF")
    assert out.stdout.strip() == "OFF"


@pytest.mark.ros
def test_env_sh_gives_a_working_ros_shell() -> None:
    out = in_clean_shell(
        "python -c 'import rclpy, bore_msgs.msg, bore_control.config, std_srvs.srv; print(\"ok\")' && "
        "command -v ros2 && ros2 pkg prefix bore_msgs"
    )
    assert out.returncode == 0, out.stderr
    lines = out.stdout.splitlines()
    assert lines[0] == "ok"
    assert lines[-1] == str(REPO / "ros2_ws" / "install" / "bore_msgs")


@pytest.mark.mission
def test_env_sh_is_idempotent() -> None:
    out = in_clean_shell(
        f'a="$PATH|$AMENT_PREFIX_PATH|$LD_LIBRARY_PATH"; . "{ENV_SH}"; '
        'b="$PATH|$AMENT_PREFIX_PATH|$LD_LIBRARY_PATH"; [ "$a" = "$b" ] && echo same'
    )
    assert out.stdout.strip() == "same", out.stderr


@pytest.mark.mission
def test_wheel_bootstrap_re_exec_is_skipped() -> None:
    if Path("/opt/ros/jazzy").exists():
        pytest.skip("ROS from /opt/ros/jazzy: no wheels, no bootstrapper")
    out = in_clean_shell('echo "$_ROS_WHEELS_BOOTSTRAP_COMPLETE"; echo "$LD_LIBRARY_PATH"')
    flag, ld_path = out.stdout.splitlines()[:2]
    assert flag == "1"
    assert str(REPO / ".venv" / "lib") in ld_path.split(":")


@pytest.mark.mission
def test_setup_names_missing_tools_before_doing_anything(tmp_path: Path) -> None:
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    for tool in ("bash", "dirname", "python3"):
        found = shutil.which(tool)
        assert found
        (bin_dir / tool).symlink_to(found)
    # A copy of the script in a checkout of its own: setup.sh makes its .venv beside its scripts/.
    checkout = tmp_path / "checkout"
    (checkout / "scripts").mkdir(parents=True)
    shutil.copy2(REPO / "scripts" / "setup.sh", checkout / "scripts" / "setup.sh")
    env = {"PATH": str(bin_dir), "HOME": str(tmp_path), "BORE_ROS_DIR": str(tmp_path / "no_ros")}
    out = subprocess.run(
        [str(bin_dir / "bash"), str(checkout / "scripts" / "setup.sh")],
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert out.returncode != 0
    for name in ("cmake", "C++ compiler", "make"):
        assert name in out.stderr
    assert "apt-get install" in out.stderr
    assert "missing system tools" in out.stderr
    # nothing was made: no .venv, no env.sh, no build
    assert sorted(p.name for p in checkout.iterdir()) == ["scripts"]
    assert [p.name for p in (checkout / "scripts").iterdir()] == ["setup.sh"]


def test_ci_script_only_runs_make_test() -> None:
    lines = [ln for ln in (REPO / ".ci" / "run").read_text().splitlines() if ln.strip()]
    assert lines[0] == "#!/usr/bin/env bash" and lines[-1] == "make test"


@pytest.mark.mission
def test_env_sh_sets_fast_dds_discovery_profile() -> None:
    out = in_clean_shell('echo "$FASTRTPS_DEFAULT_PROFILES_FILE"')
    assert Path(out.stdout.strip()).is_file()
    out = in_clean_shell('echo "$FASTRTPS_DEFAULT_PROFILES_FILE"', FASTRTPS_DEFAULT_PROFILES_FILE="/mine.xml")
    assert out.stdout.strip() == "/mine.xml"


@pytest.mark.mission
def test_fast_dds_profile_sets_a_sub_second_writer_heartbeat() -> None:
    """The default profile's reliable-writer heartbeat: with Fast DDS's 3 s, a restarted node's
    first samples were repaired only at the next heartbeat (rejoins 3, 6, 9 s late in soaks)."""
    import xml.etree.ElementTree as ET

    path = Path(in_clean_shell('echo "$FASTRTPS_DEFAULT_PROFILES_FILE"').stdout.strip())
    ns = {"f": "http://www.eprosima.com/XMLSchemas/fastRTPS_Profiles"}
    writers = ET.parse(path).getroot().findall("f:data_writer", ns)
    writers = [w for w in writers if w.get("is_default_profile") == "true"]
    assert len(writers) == 1
    period = writers[0].find("f:times/f:heartbeatPeriod", ns)
    assert period is not None
    seconds = int(period.findtext("f:sec", "0", ns)) + int(period.findtext("f:nanosec", "0", ns)) * 1e-9
    assert 0.0 < seconds <= 0.5
