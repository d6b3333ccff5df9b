# A straight bore of 1 m along the tunnel's axis (the tunnel frame's x), from the robot's start.
units: {length: m, angle: deg}
start: {position: [0.0, 0.0, 0.0], azimuth: 0.0, elevation: 0.0}
segments:
  - straight: {length: 1.0}
