"""Helper process of tests/test_ros2cli.py: publishes a known AnchorState on /cli_test/anchor at 20 Hz
(reliable, volatile) and offers the std_srvs/Trigger service /cli_test/trigger."""

from __future__ import annotations

import sys

import rclpy
from bore_msgs.msg import AnchorState
from rclpy.executors import ExternalShutdownException
from std_srvs.srv import Trigger


def main() -> int:
    rclpy.init()
    node = rclpy.create_node("cli_helper")
    pub = node.create_publisher(AnchorState, "/cli_test/anchor", 10)
    msg = AnchorState(module="fam", tick=42, axial_position=0.5)
    msg.header.stamp.sec = 3
    msg.header.stamp.nanosec = 500
    msg.header.frame_id = "fam_link"
    msg.pad_position = [0.016, 0.0165]
    msg.normal_force = [250.0, 249.5]
    msg.slipping = [False, True]

    def tick() -> None:
        msg.tick += 1
        pub.publish(msg)

    def trigger(_req: Trigger.Request, resp: Trigger.Response) -> Trigger.Response:
        resp.success = True
        resp.message = "triggered"
        return resp

    node.create_timer(0.05, tick)
    node.create_service(Trigger, "/cli_test/trigger", trigger)
    print("cli_helper ready", flush=True)
    try:
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
