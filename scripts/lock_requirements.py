#!/usr/bin/env python3
"""Write requirements/lock.txt from a verified environment: ``.venv/bin/python scripts/lock_requirements.py``.

Only distributions pip installed are listed: the ROS wheels also carry ``*.egg-info`` records of the
packages inside them (rclpy, std_msgs, ...) which are not separate PyPI projects and must not be pinned.
"""

from __future__ import annotations

import importlib.metadata as md
import sys
from pathlib import Path

SKIP = {"pip", "setuptools", "wheel"}


def locked() -> list[str]:
    rows = set()
    for dist in md.distributions():
        path = Path(str(getattr(dist, "_path", "")))
        name = dist.metadata["Name"]
        if path.suffix == ".dist-info" and (path / "INSTALLER").is_file() and name.lower() not in SKIP:
            rows.add(f"{name}=={dist.version}")
    return sorted(rows, key=str.lower)


def main() -> int:
    out = Path(__file__).resolve().parents[1] / "requirements" / "lock.txt"
    header = [
        "# Full lock of the wheel-mode environment (python 3.11, x86_64), generated from a verified venv by",
        "# scripts/lock_requirements.py. Installed by scripts/setup.sh when /opt/ros/jazzy is absent.",
        "# Top-level intent: ros-jazzy.txt, python.txt, test.txt.",
    ]
    out.write_text("\n".join(header + locked()) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
