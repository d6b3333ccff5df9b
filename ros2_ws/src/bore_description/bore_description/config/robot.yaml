# Robot parameters of the subsurface bore propagator: the single source of truth of the robot's
# geometry, masses, transmissions and limits (the soil and the plant's model parameters are
# bore_sim/config/plant.yaml). Read by the dynamics models, the URDF generator, the simulator, the
# control nodes and the tests
# (bore_description.params.load_robot_params). SI units throughout: m, kg, s, N, N m, rad.
# "paper" marks a value the paper gives; every other value is chosen here, plausibly, and the
# reason is given next to it.

geometry:
  module_diameter: 0.160      # m, paper
  drill_diameter: 0.190       # m, paper (the tunnel bore)
  pad_length: 0.050           # m, pad length along the tunnel axis (chosen: a 50 mm pad fits a 150 mm AM)
  pad_width: 0.040            # m, pad width (circumferential), visual/inertia only (chosen)
  pad_thickness: 0.010        # m, radial pad thickness; pad CoM to contact point r_p = thickness/2 (chosen)

# Per-module lengths and masses: the paper gives only totals (about 0.7 m, about 6 kg).
# Lengths sum to 0.70 m at mid stroke of both PMs; masses sum to 5.9 kg.
ehm:
  body_length: 0.120          # m, motor, gears and bearings (chosen)
  body_mass: 1.00             # kg (chosen)
  drill_length: 0.060         # m, drill bit length along the axis (chosen)
  drill_mass: 0.60            # kg (chosen)
  drill_radius_of_gyration: 0.060  # m, about the tunnel axis (a 190 mm disc-like bit: ~0.67 R)

dpm:
  length: 0.100               # m, retracted length (two plates + lead screws) (chosen)
  body_mass: 0.30             # kg, rear plate (rigid with the module behind) (chosen)
  slider_mass: 0.30           # kg, front plate moved by the lead screws (chosen)
  stroke_min: 0.0             # m, paper
  stroke_max: 0.020           # m, paper (SPEC: 20 mm, the state machine's maximal elongation)
  # The three lead screws, evenly distributed around the perimeter (paper), 120 deg apart, parallel to the
  # axis (bore_description.screw_platform). coupled: driven as one prismatic joint, the paper's
  # "simultaneously" (every result so far); independent: each screw its own (steering).
  screws: coupled
  screw_pitch_radius: 0.055   # m (chosen): TR8x2 screws (the 2 mm lead of propulsion_ratio) in nuts of 11 mm flange radius,
                              # so nut + flange reach 66 mm of the 80 mm hull radius (a 3 mm shell and margin) and leave an
                              # 88 mm free centre for the drill's cabling; a larger radius tilts less per mm of stroke difference
  screw_phase: 1.5707963267948966  # rad, screw 1 at the top (+z; angles from +y toward +z), screws 2, 3 at +120, +240 deg (chosen)
  screw_nut_radius: 0.011     # m, nut flange radius (chosen, TR8 flange nut)

fam:
  body_length: 0.150          # m (chosen)
  body_mass: 1.20             # kg (chosen)
  pad_mass: 0.15              # kg each (chosen)
  stroke_min: 0.0             # m, paper (pad travel, "[0, 25e-3] mm" means 0..0.025 m)
  stroke_max: 0.025           # m, paper

bpm:
  length: 0.100               # m (chosen, like the DPM)
  body_mass: 0.30             # kg (chosen)
  slider_mass: 0.30           # kg (chosen)
  stroke_min: 0.0             # m, paper
  stroke_max: 0.020           # m, paper
  # Three lead screws like the DPM's (see there for the reasons).
  screws: coupled
  screw_pitch_radius: 0.055   # m (chosen)
  screw_phase: 1.5707963267948966  # rad (chosen)
  screw_nut_radius: 0.011     # m (chosen)

bam:
  body_length: 0.150          # m (chosen, like the FAM)
  body_mass: 1.20             # kg (chosen)
  pad_mass: 0.15              # kg each (chosen)
  stroke_min: 0.0             # m, paper
  stroke_max: 0.025           # m, paper

# Motors and transmissions. A PID's output is the motor speed (rad/s); joint velocity =
# motor speed * ratio. Chosen so that the paper's gains give stable, well-damped loops at 100 Hz
# (see gains.yaml for the loop gains this implies).
transmission:
  anchor_ratio: 9.947e-6      # m/rad: 1 mm lead screw behind a 16:1 gearhead, 1e-3/(2 pi 16)
  anchor_motor_max_speed: 1000.0   # rad/s (~9550 rpm): pad speed <= 9.9 mm/s
  anchor_max_force: 800.0     # N, lead-screw force limit per pad
  propulsion_ratio: 3.183e-4  # m/rad: 2 mm lead, direct drive, 2e-3/(2 pi); three screws as one joint
  propulsion_motor_max_speed: 30.0 # rad/s: elongation speed <= 9.5 mm/s
  propulsion_max_force: 1000.0     # N, the three screws together
  drill_ratio: 1.0            # rad/rad, drill on the motor shaft through the gearbox (speed given at the bit)
  drill_motor_max_speed: 20.0 # rad/s at the bit (~190 rpm)
  drill_max_torque: 40.0      # N m at the bit (> 14.25 N m cutting moment)

# The drill's operating point (read by the controllers and the plant).
drilling:
  entering_angle: 1.5707963267948966  # rad, kappa_r = 90 deg, paper
  drilling_speed: 6.283185307179586   # rad/s, 60 rpm at the bit (chosen); k_c is solved from F_f at this speed

gravity: 9.81                 # m/s^2, along -y of the paper's module frame (-z in REP 103)
