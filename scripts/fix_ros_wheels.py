#!/usr/bin/env python3
"""Repair the ROS 2 Jazzy PyPI wheels installed into a virtual environment (SPEC section 6).

The wheels' exported CMake files name the include directories of the machine that built them
(``/opt/python/cpXY-cpXY/include/pythonX.Y`` and that interpreter's numpy include directory), and
their ament index ``parent_prefix_path`` entries name ``/opt/python/cpXY-cpXY``. Rewrite them to
this interpreter's include directory, ``numpy.get_include()`` and the environment prefix. Run with
the environment's own interpreter; idempotent (a second run finds nothing to rewrite).
"""

from __future__ import annotations

import re
import sys
import sysconfig
from pathlib import Path

BUILD_PREFIX = r"/opt/python/cp\d+-cp\d+[a-z]*"
NUMPY_INCLUDE = re.compile(
    BUILD_PREFIX + r"/lib/python[\d.]+[a-z]*/site-packages/numpy/(?:_core|core)/include"
)
PY_INCLUDE = re.compile(BUILD_PREFIX + r"/include/python[\d.]+[a-z]*")
PREFIX = re.compile(BUILD_PREFIX)


def repair(prefix: Path) -> int:
    """Rewrite the foreign paths under ``prefix/share``; return the number of files changed."""
    import numpy  # the environment's numpy: its include dir is what the rosidl Python typesupport needs

    py_include = sysconfig.get_paths()["include"]
    np_include = numpy.get_include()
    changed = 0
    share = prefix / "share"
    for path in share.rglob("*"):
        if not path.is_file() or path.is_symlink():
            continue
        if path.suffix != ".cmake" and "ament_index" not in path.parts:
            continue
        try:
            text = path.read_text()
        except (UnicodeDecodeError, OSError):
            continue
        if "/opt/python/cp" not in text:
            continue
        new = NUMPY_INCLUDE.sub(lambda _m: np_include, text)
        new = PY_INCLUDE.sub(lambda _m: py_include, new)
        new = PREFIX.sub(lambda _m: str(prefix), new)
        if new != text:
            path.write_text(new)
            changed += 1
    return changed


def main() -> int:
    prefix = Path(sys.argv[1] if len(sys.argv) > 1 else sys.prefix).resolve()
    n = repair(prefix)
    print(f"fix_ros_wheels: rewrote build-machine paths in {n} file(s) under {prefix}/share")
    return 0


if __name__ == "__main__":
    sys.exit(main())
