"""Simulation of the bore propagator: plant.yaml and its loader, the dynamics library, the world
(its multibody engine PyBullet or MuJoCo: engines/), the simulator node and its lockstep core, the
graph's middleware floor (lockstep_floor), and the mission's recording, bag reading, fault checks,
figures and video (mission/).

May import bore_common, bore_description and bore_msgs, nothing more: the plant never reads a
controller's file, the simulator gets the values of gains.yaml it needs as parameters, and what runs
the controllers with the plant or starts the graph sits above (bore_bringup, bore_tools).
"""
