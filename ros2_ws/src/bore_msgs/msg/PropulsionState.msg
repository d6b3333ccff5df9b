# State of one propulsion module (DPM or BPM), published by the simulator every tick.

std_msgs/Header header          # stamp: sim time; frame_id: the module's base link
uint64 tick                     # simulation tick
string module                   # "dpm" or "bpm"
float64 position                # m, elongation of the lead-screw joint (0 .. 0.020)
float64 velocity                # m/s, elongation rate
float64 actuator_force          # N, force the lead screws exert along the joint (+ = elongating)
float64 axial_position          # m, module base position along the tunnel axis (tunnel frame x)
# Independent screws (robot.yaml <module>.screws: independent; empty when coupled): screws 1..3.
float64[] screw_position        # m, each screw's length (its nut's travel, 0 .. 0.020)
float64[] screw_velocity        # m/s, each screw's rate
float64[] screw_force           # N, each screw's axial force (+ = elongating)
float64 pitch                   # rad, the front plate's tilt against the rear plate (REP 103; 0 when coupled)
float64 yaw                     # rad
