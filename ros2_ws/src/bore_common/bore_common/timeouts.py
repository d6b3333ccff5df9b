"""Wall-time waits of the lockstep protocol and the lost-command policy: the defaults of every node
parameter that sets them, and of bringup (docs/DESIGN.md, "Faults"). Pure Python, no rclpy.

Two kinds of wait, kept apart: a *start-up* wait covers discovery (a process that has just started,
or restarted, has not matched its peers yet and may need seconds on a loaded machine), a *per-tick*
wait covers one tick of a connected graph and is short, so that a dead node costs little sim time.
"""

from __future__ import annotations

#: simulator: wall s to wait for a module's command of one tick (then: hold, the module is lost)
COMMAND_TIMEOUT = 0.5
#: simulator: wall s to wait per tick for a module that missed a wait, until it answers again
LOST_COMMAND_WAIT = 0.05
#: wall s to wait for the first message after a (re)start: the simulator for a module's first command,
#: a controller for its first activation, the gait for its first completed tick (discovery)
STARTUP_TIMEOUT = 30.0
#: controller: wall s to wait for the activation of tick k-1 once it had one
ACTIVATION_WAIT = 0.5
#: controller: wall s to wait per tick for the activation while the gait is lost (after a timed-out
#: wait), until it is back: a restarting gait costs sim time at about dt / this per wall second
#: (0.1 s of sim per s), not the real-time factor; 0: answer at once (the world runs on at full speed)
LOST_ACTIVATION_WAIT = 0.1
#: gait: wall s without any module state, once ticks are flowing, before a running gait enters SAFE_HOLD
INPUT_WALL_TIMEOUT = 2.0
#: simulator: ticks a module's last command is applied again when its command is missing (lost on the
#: way or late) before the hold command; 0: the hold command at once
COMMAND_REPEAT_TICKS = 3
