"""Every bore_msgs message type round-trips between two processes with all fields intact."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest
from roundtrip_helper import TYPES  # the list the helper process round-trips: one list for both sides

pytestmark = pytest.mark.unit

HELPER = Path(__file__).with_name("roundtrip_helper.py")


@pytest.fixture(scope="module")
def received(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, dict]]:
    """Run one publisher process and one subscriber process; the subscriber's verdict per type."""
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    log = tmp_path_factory.mktemp("roundtrip") / "pub.log"
    with open(log, "wb") as out:
        pub = subprocess.Popen(
            [sys.executable, str(HELPER), "pub"],
            env=env,
            stdout=out,
            stderr=subprocess.STDOUT,
            start_new_session=True,
        )
    try:
        sub = subprocess.run(
            [sys.executable, str(HELPER), "sub", "60"], env=env, capture_output=True, text=True, timeout=120
        )
        verdicts = {}
        for line in sub.stdout.splitlines():
            if line.startswith("{"):
                row = json.loads(line)
                verdicts[row["type"]] = row
        if not verdicts:
            pytest.fail(
                f"subscriber printed nothing: rc={sub.returncode}\n{sub.stderr}\npub: {log.read_text()}"
            )
        yield verdicts
    finally:
        for sig in (signal.SIGINT, signal.SIGKILL):
            try:
                os.killpg(pub.pid, sig)
                pub.wait(timeout=10)
            except (ProcessLookupError, subprocess.TimeoutExpired):
                continue


def test_helper_covers_every_msg_file() -> None:
    import bore_msgs

    share = Path(bore_msgs.__file__).resolve().parents[4] / "share" / "bore_msgs" / "msg"
    assert sorted(p.stem for p in share.glob("*.msg")) == sorted(TYPES)


@pytest.mark.parametrize("type_name", TYPES)
@pytest.mark.ros
def test_roundtrip(received: dict[str, dict], type_name: str) -> None:
    row = received[type_name]
    assert row["ok"], f"{type_name} changed on the way: {row['diff']}"
