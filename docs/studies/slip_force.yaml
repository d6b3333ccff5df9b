# The slip study of docs/studies/slip.md: does more anchoring force remove the slip, and where does
# it stop helping? 6 forces x 2 soils x 3 friction coefficients = 36 one-cycle missions (one cycle
# holds every phase once; 14 s of CPU each, the study 4.5 min of wall time with two workers on the
# idle 2-core machine).
#   ros2 run bore_tools sweep docs/studies/slip_force.yaml --out runs/slip-force --workers 2
#   python -m bore_sim.mission.slip_study runs/slip-force --out docs/figures/slip_vs_force.png
# The holding force (the "held" test of the summary and the gait's engaged test) is set below the
# smallest anchoring force, so that 150 N is a mission and not a refused configuration.
cycles: 1
grid:
  gait.anchoring_force: [150, 200, 250, 300, 350, 400]
  soil.youngs_modulus_composite: [1.2689e6, 2.188e6]
  soil.friction_coefficient: [0.3, 0.5, 0.7]
  gait.holding_force: [140]
plots: [advancement_mm, budget_slip_ELONGATING_BPM_bam_mm, budget_slip_CONTRACTING_BPM_fam_mm]
