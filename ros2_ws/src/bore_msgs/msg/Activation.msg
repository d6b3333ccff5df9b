# Activation signals of the centralized gait state machine (paper, Table "Activation signals").
# Per module: 1 = forward / engage, 0 = hold, -1 = backward / release.
# Anchors (FAM, BAM): 1 = force control to the anchoring force, -1 = retract clear of the wall, 0 = hold.
# Propulsion (DPM, BPM): 1 = go to maximal elongation, -1 = to minimal, 0 = hold.

int8 FORWARD = 1
int8 HOLD = 0
int8 BACKWARD = -1

# Gait states (also used by GaitStatus.state).
uint8 STATE_IDLE = 0
uint8 STATE_ENGAGING = 1
uint8 STATE_DRILLING = 2
uint8 STATE_ELONGATING_BPM = 3
uint8 STATE_LOCKING_FAM = 4
uint8 STATE_CONTRACTING_BPM = 5
uint8 STATE_LOCKING_BAM = 6
uint8 STATE_DONE = 7
uint8 STATE_SAFE_HOLD = 8

std_msgs/Header header      # stamp: sim time of the module states this activation was computed from
uint64 tick                 # simulation tick of those states (lockstep: controllers use tick k-1 at tick k)
uint8 state                 # one of STATE_*
uint32 cycle                # gait cycles completed so far
int8 dpm                    # drill propulsion module activation
int8 fam                    # front anchoring module activation
int8 bpm                    # body propulsion module activation
int8 bam                    # back anchoring module activation
bool drill_on               # true while the drill is to turn at the drilling speed
bool propulsion_enabled     # interlock: false while an anchor being released still grips the wall
float64 feed_rate           # m/s, DPM speed limit: the (load-aware) feed in Drilling, the contraction holding x_DPM + x_BPM in Elongating BPM; 0 otherwise
float64 fam_force           # N per pad, FAM anchoring force target (load-aware gait); 0: the controller's own anchoring_force
float64 bam_force           # N per pad, BAM anchoring force target (load-aware gait); 0: the controller's own anchoring_force
