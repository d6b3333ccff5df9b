"""``python -m bore_tools.sweep``: the sweep's command line (:mod:`bore_tools.sweep.cli`)."""

import sys

from bore_tools.sweep.cli import main

sys.exit(main())
