"""Mission tooling: the mission record, the bag recorder and its reading, fault checks, plots, the
robot view, the video, the live view and the slip study.

``record`` and ``plots`` are pure (numpy, matplotlib): they work on a :class:`MissionRecord`,
whether it was read back from the MCAP bag of a graph run or filled directly by the in-process
loop (bore_bringup.inprocess). Only ``recorder`` imports rclpy.
"""
