"""Control modules, PID and gait state machine of the subsurface bore propagator."""
