# Robot and soil parameters of the subsurface bore propagator: the single source of truth.
# Read by the dynamics models, the URDF generator, the simulator, the control nodes and the tests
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

soil:
  youngs_modulus_composite: 2.188e+6  # Pa, E*, paper (first soil); the mission's default
  youngs_modulus_composite_soft: 1.2689e+6 # Pa, E*, paper (second soil, the AM simulation's second pad)
  restitution: 0.5            # c_e of the Pereira damping term (chosen: soft soil, inelastic)
  impact_velocity_floor: 1.0e-3  # m/s, floor on the impact velocity delta_dot^(-) (guards 1/0)
  friction_coefficient: 0.5   # pad on soil, Coulomb mu (chosen: dry sand on rubber-coated steel 0.4..0.6)
  friction_stiffness: 5.0e+5  # N/m per pad, tangential (bristle) stiffness of the stick phase: 0.25 mm elastic travel at 125 N (chosen)
  friction_damping: 1.0e+3    # N s/m per pad, tangential damping of the stick phase (chosen, ~0.4 of critical for 3 kg)
  radial_clearance: 0.015     # m, Delta R: (drill - module diameter)/2, paper (pads touch the wall at 15 mm)
  body_friction_coefficient: 0.4  # module hull (steel) on soil, Coulomb mu of body-wall contacts (chosen: steel on dry sand 0.3..0.5)

drilling:
  feed_force: 150.0           # N, target excavation (feed) force F_exc, paper
  entering_angle: 1.5707963267948966  # rad, kappa_r = 90 deg, paper
  paper_feed_rate: 5.0e-5     # m/s, v_f = 0.05 mm/s, paper (module simulation of the EHM: its k_c is solved at this feed)
  reference_feed_rate: 2.0e-4 # m/s: the simulated soil's k_c is solved from F_f = feed_force at this feed and drilling_speed
                              # (k_c = 150 / (0.25 * 190 * 0.2 mm/rev) = 15.79 N/mm^2; chosen: the default mission's feed). A property
                              # of the soil: the gait's feed rate does not change it.
  drilling_speed: 6.283185307179586   # rad/s, 60 rpm at the bit (chosen); k_c is solved from F_f at this speed
  lateral_disturbance_ratio: 0.1  # lateral force at the bit / face force, rotating with the bit, while it cuts (simulator; chosen: ~15 N at 150 N)
  moment_regularisation_speed: 0.05  # rad/s: below this forward bit speed (relative to the soil) the cutting moment falls linearly to 0,
                              # so it is continuous through a stall (0.8 % of the drilling speed; chosen)

# Compliances of the dynamics models (bore_sim.dynamics: module simulations, oracle tests). The
# paper treats the joints as ideal velocity sources and gives no connection compliance; these
# make the servos and supports stiff against the loads here while the implicit 1 ms step stays
# stable (it is for any stiffness). Not used by the PyBullet world.
model:
  prismatic_servo_stiffness: 1.0e+7   # N/m, lead-screw servo: 25 um deflection at 250 N pad force (chosen)
  prismatic_servo_damping: 2.0e+3     # N s/m, servo rate damping: ~0.8 of critical for a 0.15 kg pad on 1e7 N/m (chosen)
  revolute_servo_stiffness: 1.0e+4    # N m/rad, drill servo: 1.4 mrad wind-up at the 14 N m cutting moment (chosen)
  revolute_servo_damping: 20.0        # N m s/rad, drill servo rate damping (chosen)
  connection_stiffness: 1.0e+7        # N/m per connecting frame O0/O4: a stiff mechanical joint, um-level deflection at 10 N (chosen)
  connection_damping: 5.0e+3          # N s/m, connection damping (chosen)
  connection_rotational_stiffness: 1.0e+5  # N m/rad, connection tilt stiffness (chosen)
  connection_rotational_damping: 50.0      # N m s/rad (chosen)

# Bounds of the simulator's explicit contact forces (bore_sim.world, 1 kHz substeps).
world:
  # The damping part of every contact point's normal force (Pereira: F_el 3 (1 - c_e^2)/4 / v_imp, up to ~7e4 N s/m
  # per point at 125 N with the 1 mm/s impact floor) and the bristle damping are limited to
  # ratio * m_anchor / (4 dt) per point: the four points of the lightest anchor (1.5 kg) then give c dt / m = ratio.
  # An explicit damper is unstable beyond c dt / m = 2 (tests/test_world.py shows both sides). 0.5 gives
  # 187.5 N s/m per point; the bristle damping stated above (500 N s/m per point) is limited to it too, and the
  # simulator reports both limits when it starts (BoreWorld.damping_report).
  damping_stability_ratio: 0.5

gravity: 9.81                 # m/s^2, along -y of the paper's module frame (-z in REP 103)
