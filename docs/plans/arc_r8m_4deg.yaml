# A horizontal turn to the left that this robot can follow at the steering's default 3 deg of tilt:
# 0.05 m straight out of the start tunnel, then an arc of radius 8 m (a head tilt of 2.4 deg by the
# arc prediction, (d + L) / R) turning by 4 degrees about the local up axis (arc length 0.559 m),
# 0.609 m in all.
units: {length: m, angle: deg}
start: {position: [0.0, 0.0, 0.0], azimuth: 0.0, elevation: 0.0}
segments:
  - straight: {length: 0.05}
  - arc: {radius: 8.0, angle: 4.0, axis: [0, 0, 1]}
