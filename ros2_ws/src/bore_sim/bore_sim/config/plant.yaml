# Plant parameters of the bore propagator's simulation: the soil, its cutting law, the dynamics
# models' compliances and the simulator's numerical bounds: the single source of truth of what only
# the plant needs (bore_sim.plant.load_plant_params; the robot is bore_description/config/robot.yaml,
# the controllers' gains bore_control/config/gains.yaml). SI units. "paper" marks a value the paper
# gives; every other value is chosen here, and the reason is given next to it.
# A soil file (bringup --soil-config) overrides keys of the soil: and drilling: sections.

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
  paper_feed_rate: 5.0e-5     # m/s, v_f = 0.05 mm/s, paper (module simulation of the EHM: its k_c is solved at this feed)
  reference_feed_rate: 2.0e-4 # m/s: the simulated soil's k_c is solved from F_f = feed_force at this feed and drilling_speed
                              # (k_c = 150 / (0.25 * 190 * 0.2 mm/rev) = 15.79 N/mm^2; chosen: the default mission's feed). A property
                              # of the soil: the gait's feed rate does not change it.
  lateral_disturbance_ratio: 0.1  # lateral force at the bit / face force, rotating with the bit, while it cuts (chosen: ~15 N at 150 N)
  moment_regularisation_speed: 0.05  # rad/s: below this forward bit speed (relative to the soil) the cutting moment falls linearly to 0,
                              # so it is continuous through a stall (0.8 % of the drilling speed; chosen)
  face_sliding_mass: 0.0      # kg: 0 = the soil face is cut (above). > 0 = the paper's Unity scene, where the drill "pushes a
                              # heavy mass forward": a block of this mass that slides on the tunnel floor and is not cut
                              # (docs/studies/slip.md; 30 kg at the friction below needs 147 N, the paper's feed force)
  face_sliding_friction: 0.5  # Coulomb mu of that block on the tunnel floor (only with face_sliding_mass > 0; chosen)

# The soil face under a bit that does not cut (bore_sim.world). The paper does not model the face's
# plasticity; its Unity scene has no face at all (drilling.face_sliding_mass). elastic: the face is a
# Sneddon flat punch (k = E* D) that recedes only by the cut, so a stopped bit keeps every sub-millimetre
# stroke mismatch as load. elastoplastic (default: a cut face fails plastically; the mission runs it):
# of the indentation beyond elastic_indentation the plastic part is permanent, the face giving way to it
# at the rate 1/relaxation_time times the bit's standstill (1 - the cutting moment's engagement); the
# cut, the face's failure under a turning bit, is the Sandvik law as before, so drilling is unchanged.
# Unloading follows the elastic branch (the face does not come back).
face:
  law: elastoplastic
  elastic_indentation: 2.0e-5 # m, delta_e: volumetric threshold shear strain of sands ~1e-4 (Vucetic 1994, J. Geotech. Eng. 120(12))
                              # times the bit's diameter (strain under a rigid punch ~ delta / D): 19 um, rounded; F_e = E* D delta_e = 8.3 N
  relaxation_time: 0.2        # s, tau: the overload relaxes as exp(-t/tau) (chosen: tau -> 0, rate-independent, would drop it in one
                              # substep, a jolt on the servo chain; 0.2 s is 200 substeps and short against the gait's phases of seconds)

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
  # An explicit damper is unstable beyond c dt / m = 2 (tests/test_plant_physics.py shows both sides). 0.5 gives
  # 187.5 N s/m per point; the bristle damping stated above (500 N s/m per point) is limited to it too, and the
  # simulator reports both limits when it starts (BoreWorld.damping_report).
  damping_stability_ratio: 0.5
  # The multibody engine under the plant's laws (bore_sim.engines; --engine on bringup and inprocess):
  # pybullet (every result so far) or mujoco (the same URDF, servo law and laws; faster per substep).
  engine: pybullet

# The tunnel (bore_sim.dynamics.bore_path). straight: the tunnel frame's x axis, the paper's (every
# result before steering); swept: the path the bit has cut, a cross-section (the bit's tip and axis)
# stored per section_spacing of face advance, every wall contact against the nearest one (steering:
# inprocess --steer). A straight path gives the straight tunnel's figures bit for bit.
tunnel:
  model: straight
  section_spacing: 0.0005     # m (chosen): 0.5 mm, 36 sections per 18 mm stroke; a 2 deg turn per section would need
                              # a radius of 14 mm, so the polygon's kinks are far below the contacts' resolution
  gauge_drillability: 1.0     # swept only: the turning bit's gauge cuts the wall its rim is pressed on at this multiple of the face's
                              # Sandvik feed per newton and per mm of engaged width (k_c x the 30 mm of gauge each rim point stands for);
                              # 1 (chosen): a loose sand cut sideways as readily as ahead by cutters of the face's kind (0: the rim
                              # only presses a rigid wall, the former swept bore; a tilted bit then cannot swing, docs/DESIGN.md)

# The drill head's IMU (bore_sim.imu): what a real robot would carry, published on /ehm/imu
# (sensor_msgs/Imu) and fed to the estimator; nothing else of the head's true pose reaches the
# controllers. Errors per axis (bore_common.imu_noise): the defaults of its DEFAULT_IMU_NOISE, of the
# order of a consumer MEMS IMU (the datasheet class of Bosch's BMI088 or TDK's ICM-42688), at the noisy
# end because a drill head vibrates; provisional until a part is chosen (docs/steering.md).
imu:
  gyro_noise_density: 2.443461e-4      # rad/s/sqrt(Hz): 0.014 deg/s/sqrt(Hz), consumer MEMS white noise
  gyro_bias_random_walk: 8.080228e-7   # rad/s/sqrt(s): the bias wanders by 10 deg/h (1 sigma) within an hour
  gyro_initial_bias: 4.848137e-5       # rad/s, 1 sigma: 10 deg/h left after averaging the gyro at rest before the start
  accel_noise_density: 1.863264e-3     # m/s^2/sqrt(Hz): 190 ug/sqrt(Hz), consumer MEMS accelerometer
  accel_bias_random_walk: 1.0e-5       # m/s^2/sqrt(s) (chosen)
  seed: 1                              # the noise's seed: the same seed, the same readings (chosen)
  rate: 100.0                          # Hz, one sample per control tick (the control rate must be a whole multiple)
