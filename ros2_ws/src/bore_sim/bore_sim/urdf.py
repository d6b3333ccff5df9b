"""Moved to :mod:`bore_description.urdf` (kept for one release: import from there)."""

from bore_description.urdf import (  # noqa: F401
    JOINT_NAMES,
    PACKAGE_URDF,
    ROBOT_NAME,
    RobotLayout,
    generate_urdf,
    installed_urdf_path,
    main,
    write_urdf,
)
