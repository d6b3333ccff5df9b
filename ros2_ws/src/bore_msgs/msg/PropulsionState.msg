# State of one propulsion module (DPM or BPM), published by the simulator every tick.

std_msgs/Header header          # stamp: sim time; frame_id: the module's base link
uint64 tick                     # simulation tick
string module                   # "dpm" or "bpm"
float64 position                # m, elongation of the lead-screw joint (0 .. 0.020)
float64 velocity                # m/s, elongation rate
float64 actuator_force          # N, force the lead screws exert along the joint (+ = elongating)
float64 axial_position          # m, module base position along the tunnel axis (tunnel frame x)
