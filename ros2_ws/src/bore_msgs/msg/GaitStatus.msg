# Status of the centralized gait state machine. state uses Activation.STATE_* values.

std_msgs/Header header          # stamp: sim time
uint64 tick                     # tick of the last module states processed
uint8 state                     # Activation.STATE_*
string state_name               # e.g. "DRILLING"
uint32 cycle                    # gait cycles completed
uint32 cycles_target            # cycles after which the gait enters DONE
float64 time_in_state           # s (sim time) since the current state was entered
bool running                    # true between start and DONE, false in IDLE, DONE and SAFE_HOLD
string reason                   # why the last transition happened (e.g. "FAM anchored", "stale input: /bam/state")
uint32 dropped_inputs           # module states dropped for holding NaN or inf
string resume_state_name        # in SAFE_HOLD: the state /gait/resume returns to, else ""
# Why the gait is in SAFE_HOLD (bore_control.gait.HoldCause); HOLD_NONE outside it. The gait resumes
# a stale-input hold itself (bounded: gains.yaml gait.stale_resume_*); /gait/resume lifts
# REQUESTED, STALE_INPUT (once fresh), RESTARTED and INPUT_SILENT; TIME_LIMIT and STALE_LIMIT are final.
uint8 HOLD_NONE=0
uint8 HOLD_REQUESTED=1
uint8 HOLD_STALE_INPUT=2
uint8 HOLD_RESTARTED=3
uint8 HOLD_INPUT_SILENT=4
uint8 HOLD_TIME_LIMIT=5
uint8 HOLD_STALE_LIMIT=6
uint8 hold_cause
