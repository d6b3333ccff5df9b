# The gyro's turn-on bias against the estimate along a plan (docs/studies/steering.md):
#   ros2 run bore_tools sweep docs/studies/steering_bias.yaml --out runs/sweep-steering-bias --workers 1
# 3 points of 4 cycles each (about 54 mm of straight_1m), steering on the estimate. The bias is
# plant.yaml's imu.gyro_initial_bias (1 sigma of the turn-on draw, rad/s): 0, the default 10 deg/h,
# and 30 deg/h; the seed fixed, so the three points draw the same unit normal numbers.
cycles: 4
plan: {file: ../plans/straight_1m.yaml, true_pose: false}
grid:
  imu.gyro_initial_bias: [0.0, 4.848137e-5, 1.454441e-4]
plots: [tracking_lateral_max_mm, tracking_vertical_max_mm, estimate_position_error_mm]
