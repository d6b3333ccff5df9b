"""The robot's description: robot.yaml, :class:`~bore_description.params.RobotParams` and its loader,
the module order (``MODULES``), the validation helpers every parameter file uses, and the URDF.

The bottom of the dependency order, pure Python (PyYAML). May import no other package of the project,
and no rclpy.
"""
