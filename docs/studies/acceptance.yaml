# The acceptance grid (in-process, 3 cycles): one parameter at a time around the default,
# plus the four corners of the feed x E* plane. Run with
#   python -m bore_tools.acceptance --out runs/acceptance --workers 2
# (the sweep command runs full products or random designs and refuses a whole study when a point is
# refused, so this grid has its own runner: bore_tools/acceptance.py). Every case must end
# "DONE, held", "refused" (before anything starts) or "stopped, held" (SAFE_HOLD with a named reason).
cycles: 3
max_sim_time: 2000
cases:
  - {name: default}
  - {name: feed-1e-4, feed_rate: 1.0e-4}
  - {name: feed-4e-4, feed_rate: 4.0e-4}
  - {name: feed-6e-4, feed_rate: 6.0e-4}
  - {name: feed-1e-3, feed_rate: 1.0e-3}
  - {name: E-8e5, youngs_modulus: 8.0e+5}
  - {name: E-1.2689e6, youngs_modulus: 1.2689e+6}
  - {name: E-4e6, youngs_modulus: 4.0e+6}
  - {name: mu-0.2, friction: 0.2}
  - {name: mu-0.3, friction: 0.3}
  - {name: mu-0.8, friction: 0.8}
  - {name: force-150, anchoring_force: 150}
  - {name: force-210, anchoring_force: 210}
  - {name: force-400, anchoring_force: 400}
  - {name: feed-1e-4-E-8e5, feed_rate: 1.0e-4, youngs_modulus: 8.0e+5}
  - {name: feed-1e-4-E-4e6, feed_rate: 1.0e-4, youngs_modulus: 4.0e+6}
  - {name: feed-1e-3-E-8e5, feed_rate: 1.0e-3, youngs_modulus: 8.0e+5}
  - {name: feed-1e-3-E-4e6, feed_rate: 1.0e-3, youngs_modulus: 4.0e+6}
