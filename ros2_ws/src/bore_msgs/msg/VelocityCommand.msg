# Velocity command of one control module to the simulator (or the hardware).

std_msgs/Header header          # stamp: sim time of the state this command answers
uint64 tick                     # simulation tick this command answers (lockstep)
string module                   # "ehm", "dpm", "fam", "bpm" or "bam"
string[] joint_names            # joints commanded, e.g. ["fam_pad_right_joint", "fam_pad_left_joint"]
float64[] joint_velocity        # m/s (prismatic) or rad/s (revolute), one per joint name
float64[] motor_velocity        # rad/s, motor speed before the transmission, one per joint name
