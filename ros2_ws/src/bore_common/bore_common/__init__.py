"""What the controllers (bore_control) and the simulator (bore_sim) share: the node toolkit
(node_common: validated parameters, ``run()``, the executor choice) and the executor every node spins
on (wait_set_executor), the QoS profiles (qos), sim time <-> stamps (stamps), the lockstep protocol's
waits (timeouts), the gait's states (gait_states), the fault injection (faults) and the head IMU's
seeded error model (imu_noise).

May import bore_description and bore_msgs. stamps, timeouts, gait_states, faults and imu_noise are
plain Python without rclpy; node_common, qos and wait_set_executor import rclpy.
"""
