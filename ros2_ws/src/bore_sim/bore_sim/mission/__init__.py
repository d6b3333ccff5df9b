"""Mission tooling around the bringup: recording, summary, plots, the in-process loop.

``summary`` and ``plots`` are pure (numpy, matplotlib): they work on a :class:`MissionRecord`,
whether it was read back from the MCAP bag of a graph run or filled directly by the in-process
loop. Only ``recorder`` imports rclpy.
"""
