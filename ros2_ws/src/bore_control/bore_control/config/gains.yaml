# Controller gains and gait parameters: the single source of truth for control.
# Read by bore_control.config.load_gains, the control nodes (as parameter defaults), the module
# simulations and the tests. Gains are the paper's (Table "Controller gains").
#
# Units. Every PID outputs a motor speed in rad/s (limited to the motor's speed, then turned into
# a joint velocity by the transmission ratio of robot.yaml). Errors:
#   anchor:     normal force, N      -> loop gain Kp * contact stiffness * ratio
#               = 4 * ~2.4e5 N/m * 9.947e-6 m/rad ~ 9.5 1/s   (stable and well damped at 100 Hz)
#   propulsion: position, mm         -> loop gain Kp * ratio = 100 rad/s/mm * 0.3183 mm/rad ~ 32 1/s
#               (in metres the paper's Kp = 100 would give 0.03 1/s: the robot would never move;
#                millimetres are the unit the paper plots PM displacement in)
#   drill:      speed, rad/s         -> Kp = 1, Ki = 5 1/s, then a first-order lag (tau = 0.2 s) on the command
#
# Switches. Every departure of the controller and the gait from the paper is a key below marked
# "switch", with the paper's value and the project's improved one (docs/deviations.md: what each
# does and its effect on the default mission in mm). gait.mode names the profile: `--gait paper`
# (the default, `make run`) sets every switch to the paper's value, `--gait load-aware` to the
# improved one (bore_control.config.PROFILES). A file may flip single switches: the run summary
# names the profile, every switch's value and those that differ from the profile.

control_rate: 100.0           # Hz. PM deadbeat bound: Kp*ratio/rate = 0.32 < 1. tests/test_bench_convergence.py: 100 vs 200 Hz, 1 cycle at 0.4 mm/s in-process: advancement 17.557 vs 17.531 mm (50 Hz: 17.629 mm, also within 0.5 mm; kept at 100 Hz: two unit tests assume it)

anchor:
  # The paper's force PID (law: per_pad, on each pad; common_differential: on the mean normal force of
  # the two pads, both alike). The body floats between its pads: their force difference is the lateral
  # load it carries and no pad command changes it at rest, so common_differential controls only the
  # mean and centres the body by the travel difference (bore_control.control_laws).
  kp: 4.0                     # rad/s per N, paper
  ki: 1.0                     # rad/s per N s, paper
  kd: 0.005                   # rad/s per N/s, paper
  derivative_filter_tau: 0.02 # s, first-order filter on the derivative of the measurement (chosen)
  retract_position: 0.010     # m, release target: 5 mm clear of the wall (chosen)
  retract_gain: 20.0          # 1/s, P gain of the retract position loop, output joint velocity (chosen;
                              # gain*dt = 0.2 at 100 Hz: 200 1/s gave gain*dt = 2, a sustained oscillation)
  law: per_pad                # switch: per_pad (paper: a force PID per pad) | common_differential (one PID on
                              # the mean force plus centring_gain on the travel difference)
  release: paper              # switch: paper (activation -1 = backwards at the motor's speed limit, to the stroke
                              # minimum) | retract_to (P loop, retract_gain, to retract_position)
  centring_gain: 5.0          # 1/s, differential mode (opposite on the two pads): P loop driving the pad travel
                              # difference q_right - q_left to zero, so the body stays centred between them and a
                              # steady lateral load cannot walk it sideways (chosen: gain*dt = 0.05 at 100 Hz, a
                              # 0.2 s time constant, slower than the force loop's ~0.1 s; the lead screws are not
                              # back-drivable, so the travel difference is a pure integrator of the commands)

propulsion:
  kp: 100.0                   # rad/s per mm, paper
  ki: 1.0                     # rad/s per mm s, paper
  kd: 0.1                     # rad/s per mm/s, paper
  derivative_filter_tau: 0.02 # s (chosen)

drill:
  kp: 1.0                     # (rad/s)/(rad/s), paper
  ki: 5.0                     # 1/s, paper
  kd: 0.0                     # paper
  reference_filter_tau: 0.0   # s, optional first-order filter on the speed reference (off: the
                              # paper's 0.2 s filter is the command lag below, not a reference filter)
  command_filter_tau: 0.2     # s, paper: the EHM controller "is additionally amplified by a first-order
                              # transfer function with a time constant of 0.2" = a first-order lag in
                              # series with the PID output (the motor command). The velocity servo follows
                              # its command within a tick, so the PID sees 1/(0.2 s + 1) and Kp = 1, Ki = 5
                              # give 0.2 s^2 + 2 s + 5 = 0.2 (s + 5)^2: a critically damped double pole at
                              # s = -5 (the PI zero cancels one: speed/reference = 1/(0.2 s + 1), a slow
                              # spin-up). As a reference filter in front of a PID on the direct servo the
                              # loop has poles near -0.975 (z): it alternated and limit-cycled at speed.

gait:
  anchoring_force: 250.0      # N per pad, paper
  force_tolerance: 12.5       # N: a pad counts as anchored at >= anchoring_force - tolerance (5%)
  anchor_dwell: 0.0           # s, switch: 0 (paper: the state switches when the force reaches its value) | 0.2
                              # (both pads must stay anchored this long before a lock state ends)
  release_force: 5.0          # N: a released anchor is clear when both pads are below this
  holding_force: 200.0        # N: "held" in the run summary = both pads of an anchor at or above this
  pm_safety_threshold: 0.001  # m: PMs stop this short of their limits (paper's safety thresholds)
  position_tolerance: 1.0e-4  # m: a PM has reached its target (limit minus threshold) within this
  cycles: 3                   # paper's scenario
  mission_feed_rate: 2.0e-4   # m/s: 0.2 mm/s fits 3 cycles of 18 mm in about 300 s (paper's 0.05 mm/s cannot)
  stale_timeout: 0.5          # s (sim time): inputs older than this put the gait in SAFE_HOLD (cause STALE_INPUT)
  # The gait's own resume after a stale input (once every input is fresh again), bounded: a hold
  # beyond either limit is final (cause STALE_LIMIT, the mission stops with exit 6). A resume does
  # not restart the resumed state's time limit.
  stale_resume_max: 5         # stale holds resumed within stale_resume_window (chosen: a restart of each of the
                              # five controllers in one window)
  stale_resume_window: 60.0   # s of sim time (chosen)
  stale_hold_limit: 30.0      # s of sim time a single stale hold may last (the supervisor's former limit)
  # Hysteresis of the interlock's tests (both stricter than the plain threshold, never looser):
  engage_hysteresis: 5.0      # N: an anchor becomes engaged at holding_force + this and stays engaged while >= holding_force
  clear_hysteresis: 0.0       # N: a released anchor becomes clear below release_force - this and stays clear while < release_force
                              # (0: 1 N made the default mission one tick longer in ELONGATING_BPM, same advancement; the retracted
                              # pads leave the wall, they do not chatter)
  # Time limits (s of sim time) of the running states: a state whose exit condition stays false this
  # long puts the gait in SAFE_HOLD with a reason naming the condition, and bringup and the in-process
  # mission stop (exit 6). Default mission per state and cycle: ENGAGING 0.2 s, DRILLING ~91 s (18 mm at
  # 0.2 mm/s), ELONGATING_BPM ~2 s, LOCKING_* ~1 s, CONTRACTING_BPM ~2 s.
  engaging_time_limit: 30.0
  drilling_time_limit: 600.0  # >= 18 mm / feed: a feed below 3e-5 m/s is refused (paper's 5e-5 needs 360 s)
  elongating_bpm_time_limit: 60.0
  locking_fam_time_limit: 30.0
  contracting_bpm_time_limit: 60.0
  locking_bam_time_limit: 30.0
  # Load-aware feed (DRILLING): the DPM's feed is scaled down (never up) when the measured load on the
  # bit exceeds what the drill and the anchors take. The limits are the control side's own (this file,
  # the drill's torque rating in robot.yaml's transmission), never the soil's parameters; the load is
  # measured (DrillState.cutting_torque and feed_force, AnchorState.slipping). The summary reports any
  # limiting with its figure. Default mission: 14.25 N m and 150 N, below both limits (feed unchanged).
  feed_torque_fraction: 0.8   # the cutting moment may use this fraction of transmission.drill_max_torque
                              # (0.8 x 40 = 32 N m: the rest is the speed loop's margin, so the bit never stalls)
  feed_force_limit: 250.0     # N, the most feed force drilling may put on the anchors (chosen: 4 pads x 250 N
                              # with mu 0.25 of margin below the 0.5 of robot.yaml's nominal pad)
  feed_adapt_rate: 2.0        # 1/s, d ln(scale)/dt = -rate ln(load/limit): 63 % of the way to the limit in 0.5 s,
                              # slower than the drill's 0.2 s speed loop it acts through (chosen)
  feed_scale_min: 0.02        # the feed is never scaled below this (a feed that would need less ends on
                              # drilling_time_limit with the limit named)
  slip_feed_fraction: 0.8     # a gripping anchor that slips while drilling lowers the feed force limit to
                              # this fraction of the feed force measured then (the anchors' friction, measured)
  # x_DPM = x_BPM (paper, gait figure): while the BPM elongates the DPM contracts by as much, so the head
  # stays at the face. The DPM's speed limit in ELONGATING_BPM = the BPM's measured speed + this gain x
  # (x_DPM + x_BPM - its value at the phase start).
  head_hold_gain: 10.0        # 1/s (chosen: gain x dt = 0.1 at 100 Hz, well inside the one-tick-delay bound of 1)
  # The profile and the gait's switches (bringup/inprocess/bench/sweep --gait): paper = the paper's
  # controller; load-aware = the project's: every switch at its improved value, among them the
  # anchoring force following the axial load (load_aware_* below) that names it.
  mode: paper                 # the profile: paper | load-aware (bringup/inprocess/sweep --gait set it and every switch)
  feed: paper                 # switch: paper (the DPM feeds at mission_feed_rate) | load_aware (scaled by the drill's
                              # speed ratio, limited by the measured cutting moment and feed force: feed_* above)
  elongation: independent     # switch: independent (paper: DPM and BPM each run their position PID to their
                              # target; the phase ends when both are there) | head_hold (the DPM follows the BPM,
                              # head_hold_gain; the phase also ends when x_DPM + x_BPM is back)
  interlock: none             # switch: none (paper: the activation table as it is) | anchorage (never release the
                              # last engaged anchor; no propulsion until the released anchor is clear)
  anchor_target: constant     # switch: constant (paper: anchoring_force) | load_aware (the load_aware_* target)
  stroke_end: safety_threshold # switch: safety_threshold (paper: pm_safety_threshold short of the limits) |
                              # actuator_margin (load_aware_stroke_margin short)
  # Load-aware anchoring. Target per pad = margin x load / (2 pads x mu), within [force_min,
  # force_max]; load = the largest of the measured feed force and the DPM and BPM actuator forces
  # (in the single-anchor phases one anchor carries all of it). mu is the control side's assumed
  # pad friction (the plant's soil stays unknown here); each slip of a gripping anchor lowers it.
  load_aware_friction: 0.5       # mu assumed at the start (the nominal pad on soil of the design, chosen)
  load_aware_friction_min: 0.2   # mu is never assumed below this (chosen: the low end of the acceptance range)
  load_aware_slip_fraction: 0.8  # a gripping anchor slipping load_aware_slip_ticks in a row multiplies the assumed mu by this (chosen)
  load_aware_slip_ticks: 3       # ticks (chosen: the default mission's BAM slips 1-2 ticks as the FAM lets go, the
                                 # load moving over faster than the force loop; that is no sign of a lower mu)
  load_aware_margin: 1.7         # the friction capacity is this many times the load (mu 0.5 -> 0.29 used; the
                                 # two pads of an anchor share the load unevenly, up to 65 / 35 in the default mission)
  load_aware_force_min: 220.0    # N: >= holding_force + engage_hysteresis + force_tolerance = 217.5 N, so an
                                 # anchor at its target always counts as held, engaged and anchored
  load_aware_force_max: 400.0    # N: the pads' force limit of this gait (transmission.anchor_max_force is 800 N)
  load_aware_force_fall_tau: 1.0 # s: the target falls with this time constant (rises at once)
  # Stroke completion: the PM position loop drives to this short of the stroke limits (the actuator's
  # position limit, the material margin); the gait moves on within position_tolerance of it, so a
  # stroke ends 0.1 to 0.2 mm short of its limit (the paper's gait: pm_safety_threshold, 1 mm).
  load_aware_stroke_margin: 1.0e-4 # m
