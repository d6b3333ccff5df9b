# A climb in the vertical plane: 0.2 m straight, an arc of radius 2 m pitching the bore up by
# 5 degrees (about the local -y axis: REP 103's positive pitch dives), then 0.5 m at 5 degrees up.
units: {length: m, angle: deg}
start: {position: [0.0, 0.0, 0.0], azimuth: 0.0, elevation: 0.0}
segments:
  - straight: {length: 0.2}
  - arc: {radius: 2.0, angle: 5.0, axis: [0, -1, 0]}
  - straight: {length: 0.5}
