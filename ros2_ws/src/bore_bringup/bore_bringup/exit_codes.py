"""Exit codes of ``bringup`` (and of the missions bench and sweep run through it)."""

EXIT_OK = 0  # mission DONE
EXIT_ERROR = 1
EXIT_BAD_PARAMETERS = 2  # bad options or configuration files: nothing started
EXIT_NODE_DIED = 3
EXIT_WALL_TIME = 4  # --max-wall-time reached
EXIT_NOT_CONNECTED = 5  # the graph did not connect (or another graph runs on the domain)
EXIT_STOPPED = 6  # the gait stopped the mission in SAFE_HOLD (a state's time limit, a stale hold)
EXIT_ANCHORAGE = 7  # DONE or stopped, but some tick came with no held anchor
