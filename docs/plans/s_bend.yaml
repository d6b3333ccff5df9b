# An S-bend in the horizontal plane: left by 15 degrees, then right by 15 degrees (radius 2 m each),
# ending parallel to the start axis about 0.136 m to the left of it.
units: {length: m, angle: deg}
start: {position: [0.0, 0.0, 0.0], azimuth: 0.0, elevation: 0.0}
segments:
  - straight: {length: 0.2}
  - arc: {radius: 2.0, angle: 15.0, axis: [0, 0, 1]}
  - arc: {radius: 2.0, angle: 15.0, axis: [0, 0, -1]}
  - straight: {length: 0.2}
