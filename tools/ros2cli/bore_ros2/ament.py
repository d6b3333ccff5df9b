"""Ament resource index look-ups (what ros2run and ros2interface do through ament_index_python)."""

from __future__ import annotations

import os
from pathlib import Path


class PackageNotFound(LookupError):
    """The package is not in the ament index."""


def prefixes() -> list[Path]:
    return [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]


def package_prefix(package: str) -> Path:
    for prefix in prefixes():
        if (prefix / "share" / "ament_index" / "resource_index" / "packages" / package).is_file():
            return prefix
    raise PackageNotFound(package)


def packages() -> dict[str, Path]:
    """Every package in the index, mapped to the first prefix that has it."""
    found: dict[str, Path] = {}
    for prefix in prefixes():
        index = prefix / "share" / "ament_index" / "resource_index" / "packages"
        if index.is_dir():
            for marker in index.iterdir():
                found.setdefault(marker.name, prefix)
    return found


def executables(package: str) -> list[Path]:
    """Executable files in <prefix>/lib/<package>, as ros2run looks for them."""
    libdir = package_prefix(package) / "lib" / package
    found: list[Path] = []
    for dirpath, _dirs, files in os.walk(libdir):
        for name in files:
            path = Path(dirpath) / name
            if os.access(path, os.X_OK):
                found.append(path)
    return sorted(found)


def share_dir(package: str) -> Path:
    return package_prefix(package) / "share" / package
