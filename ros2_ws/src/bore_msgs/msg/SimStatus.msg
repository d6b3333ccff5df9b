# Status of the simulator, published every tick.

uint8 MODE_LOCKSTEP = 0
uint8 MODE_REAL_TIME = 1

std_msgs/Header header          # stamp: sim time
uint64 tick                     # simulation tick
uint8 clock_mode                # MODE_*
uint64 body_wall_contact_ticks  # ticks in which any module body (not pad, not bit) touched the wall
uint64 rejected_commands        # commands dropped for NaN or inf values or wrong joint names
uint64 clamped_commands         # commands clamped to the motor speed limit
uint64 command_timeouts         # ticks where a module did not answer in time and got its hold command
string[] timed_out_modules      # modules that timed out in this tick
float64 real_time_factor        # sim seconds per wall second over the last second
string[] lost_modules           # lockstep: modules that missed a wait and are waited for only briefly
uint64 dropped_commands         # commands lost to an injected drop fault (bore_common.faults)
uint64 repeated_commands        # missing commands (lost or late) replaced by the module's last one (command_repeat_ticks)
string stopped_reason           # why the simulator stopped stepping ("" while it steps): a jam (stop_on_jam)
