# State of the excavation head module (EHM), published by the simulator every tick.

std_msgs/Header header          # stamp: sim time; frame_id: the module's base link
uint64 tick                     # simulation tick
float64 speed                   # rad/s, drill speed about the tunnel axis
float64 cutting_torque          # N m, cutting moment of the soil on the bit (resists rotation)
float64 motor_torque            # N m, torque the drill motor exerts
float64 feed_force              # N, axial force between bit and soil face (>= 0)
float64 face_position           # m, soil face position along the tunnel axis (tunnel frame x)
float64 feed_rate               # m/s, rate at which the face recedes (the cut advances)
float64 axial_position          # m, module base position along the tunnel axis (tunnel frame x)
