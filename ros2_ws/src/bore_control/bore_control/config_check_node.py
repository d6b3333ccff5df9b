"""``config_check``: load and validate the robot and gains files, publish a latched summary on /bore/config.

A small real node so ``ros2 run`` can be shown working end to end: it declares its two parameters with
descriptors, validates the files with :mod:`bore_control.config` (exiting non-zero with the loader's
message on a bad file) and publishes a YAML summary of the loaded parameters as a transient-local
``std_msgs/String`` so late subscribers get it; it then spins until Ctrl-C.
"""

from __future__ import annotations

import dataclasses
import sys
from typing import Any

import rclpy
import yaml
from bore_common.qos import LATCHED_QOS
from rcl_interfaces.msg import ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from std_msgs.msg import String

from bore_control import config


def _plain(value: Any) -> Any:
    """Dataclasses, tuples and paths as YAML-safe builtins."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, (str, int, float, bool)) or value is None:
        return value
    return str(value)


def summary_yaml(robot_file: str, gains_file: str) -> str:
    """Load and validate both files; return the YAML summary (raises config.ParameterError)."""
    robot = config.load_robot_params(robot_file)
    gains = config.load_gains(gains_file)
    doc = {
        "robot_file": robot_file,
        "gains_file": gains_file,
        "robot": _plain(robot),
        "gains": _plain(gains),
    }
    return yaml.safe_dump(doc, sort_keys=False)


class ConfigCheckNode(Node):
    """Validates the parameter files and publishes their summary once, latched."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__("config_check", **kwargs)
        robot_file = self.declare_parameter(
            "robot_file",
            str(config.robot_file()),  # $BORE_ROBOT_CONFIG if set: the file every node loads
            ParameterDescriptor(
                description="Path of the robot parameter file (robot.yaml; default "
                f"${config.ROBOT_ENV} or the packaged one)",
                read_only=True,
            ),
        ).value
        gains_file = self.declare_parameter(
            "gains_file",
            str(config.gains_file()),  # $BORE_GAINS_CONFIG if set
            ParameterDescriptor(
                description="Path of the controller gains file (gains.yaml; default "
                f"${config.GAINS_ENV} or the packaged one)",
                read_only=True,
            ),
        ).value
        self.summary = summary_yaml(robot_file, gains_file)  # ParameterError propagates to main()
        self.publisher = self.create_publisher(String, "/bore/config", LATCHED_QOS)
        self.publisher.publish(String(data=self.summary))
        self.get_logger().info(f"parameters valid: robot_file={robot_file} gains_file={gains_file}")


def main(args: list[str] | None = None) -> int:
    from bore_common.node_common import help_requested, print_node_help

    if help_requested(sys.argv[1:] if args is None else args):
        return print_node_help(ConfigCheckNode, "config_check")
    rclpy.init(args=args)
    node: ConfigCheckNode | None = None
    try:
        node = ConfigCheckNode()
        rclpy.spin(node)
    except (config.ParameterError, ValueError) as exc:
        rclpy.logging.get_logger("config_check").error(str(exc))
        return 1
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
