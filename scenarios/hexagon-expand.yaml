version: 1
name: hexagon-expand
description: Six Fireflies fly radially out from a 1.5 m hexagon at 2 m to a 5 m hexagon at 3 m; no paths cross.
duration: 10
goal_tolerance: 0.25
vehicle: firefly
world:
  bounds: {min: [-8, -8, 0], max: [8, 8, 6]}
# Vertex k at angle 60k degrees; every drone stays on its own radial line, so a controller
# without collision avoidance flies this safely (neighbouring paths are >= 1.5 m apart).
agents:
  - {name: d1, start: [1.5, 0, 2], goal: [5, 0, 3]}
  - {name: d2, start: [0.75, 1.299038, 2], goal: [2.5, 4.330127, 3]}
  - {name: d3, start: [-0.75, 1.299038, 2], goal: [-2.5, 4.330127, 3]}
  - {name: d4, start: [-1.5, 0, 2], goal: [-5, 0, 3]}
  - {name: d5, start: [-0.75, -1.299038, 2], goal: [-2.5, -4.330127, 3]}
  - {name: d6, start: [0.75, -1.299038, 2], goal: [2.5, -4.330127, 3]}
controller: {type: tracking, dt: 0.1, horizon: 20}
simulation: {rate: 1000, seed: 1}
