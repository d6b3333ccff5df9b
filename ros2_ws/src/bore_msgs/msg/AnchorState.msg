# State of one anchoring module (FAM or BAM), published by the simulator every tick.
# Index 0 is the right pad (paper +z, REP 103 -y), index 1 the left pad (paper -z, REP 103 +y).

std_msgs/Header header          # stamp: sim time; frame_id: the module's base link
uint64 tick                     # simulation tick
string module                   # "fam" or "bam"
float64[2] pad_position         # m, outward pad travel from fully retracted (0 .. 0.025; wall contact at 0.015)
float64[2] pad_velocity         # m/s, outward pad travel rate
float64[2] normal_force         # N, wall force on the pad along its travel axis (>= 0)
float64[2] axial_friction       # N, friction on the pad along the tunnel axis (+ = forward, toward the face)
float64[2] lateral_friction     # N, friction on the pad along the circumferential direction (+ = REP 103 +z side)
bool[2] slipping                # true where |friction| reached mu * normal force and the pad slides
float64 axial_position          # m, module base position along the tunnel axis (tunnel frame x)
