# Axial positions of all modules in the tunnel frame (x along the tunnel axis toward the face),
# published by the simulator every tick. Origin: the BAM base position at start.

std_msgs/Header header          # stamp: sim time; frame_id: "tunnel"
uint64 tick                     # simulation tick
float64 ehm                     # m, excavation head module base
float64 dpm                     # m, drill propulsion module base
float64 fam                     # m, front anchoring module base
float64 bpm                     # m, body propulsion module base
float64 bam                     # m, back anchoring module base
float64 face                    # m, soil face
float64 lateral_offset          # m, largest radial offset of a module axis from the tunnel axis
