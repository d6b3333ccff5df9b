# A horizontal turn to the left: 0.2 m straight out of the start tunnel, then an arc of radius 2 m
# turning by 30 degrees about the local up axis (arc length 1.047 m), 1.247 m in all.
units: {length: m, angle: deg}
start: {position: [0.0, 0.0, 0.0], azimuth: 0.0, elevation: 0.0}
segments:
  - straight: {length: 0.2}
  - arc: {radius: 2.0, angle: 30.0, axis: [0, 0, 1]}
