# Example parameter study for `sweep` (docs/sweep.md):
#   ros2 run bore_tools sweep docs/studies/example.yaml --out runs/sweep-example
# 3 x 2 = 6 one-cycle missions: how far the robot gets and how much its anchors slip when the
# anchoring force and the soil's stiffness change. Dotted keys: the section decides the file
# (gait. -> gains.yaml, soil. -> robot.yaml).
cycles: 1
grid:
  gait.anchoring_force: [210, 250, 300]
  soil.youngs_modulus_composite: [1.5e6, 2.188e6]
plots: [advancement_mm, slip_ELONGATING_BPM_fam_mm, slip_CONTRACTING_BPM_bam_mm, peak_pad_force_fam_right_n]

# A Latin-hypercube design instead of the grid (give one of them, not both):
# random:
#   gait.anchoring_force: [210, 300]
#   soil.friction_coefficient: [0.3, 0.6]
# points: 20
# seed: 1
# max_sim_time: 400     # sim seconds after which an in-process point stops (default 2000)
