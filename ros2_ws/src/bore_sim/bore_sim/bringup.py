"""Alias of ``ros2 run bore_bringup bringup`` for one release: the bringup moved to bore_bringup.

``ros2 run bore_sim bringup`` and ``python -m bore_sim.bringup`` still work and run the same
command; this module is removed in the next release. It is the one place bore_sim imports the
package above it.
"""

from __future__ import annotations

import sys

from bore_bringup.bringup import main

__all__ = ["main"]

if __name__ == "__main__":
    sys.exit(main())
