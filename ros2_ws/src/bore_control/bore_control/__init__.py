"""Control of the bore propagator: gains.yaml and its loader, PID, the control laws, the gait state
machine, the lockstep cores of the controllers and the gait, the bore plan, the pose estimator, the
steering law, and their ROS nodes.

May import bore_common, bore_description and bore_msgs. The cores (config, pid, control_laws, gait,
module_controller, tick_sync, conversions, plan: the bore plan, estimator: dead reckoning, steering_law:
the steering law) are plain Python without rclpy; plan_path turns a plan into a nav_msgs/Path
(message types, no rclpy node); lockstep_controller and the ``*_node`` modules import rclpy. Never
imports bore_sim.
"""
