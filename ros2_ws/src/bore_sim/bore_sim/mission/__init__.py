"""Mission tooling: recording, summary, plots, the in-process loop, and the node processes.

``summary`` and ``plots`` are pure (numpy, matplotlib): they work on a :class:`MissionRecord`,
whether it was read back from the MCAP bag of a graph run or filled directly by the in-process
loop. ``processes`` and ``shm`` start, watch and stop node processes (bringup, bench, sweep and the
``ros2`` command use them). Only ``recorder`` imports rclpy.
"""
