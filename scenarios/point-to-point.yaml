version: 1
name: point-to-point
description: One Firefly flies from (0, 0, 1) to (6, 4, 3) in open space.
duration: 25
goal_tolerance: 0.25
vehicle: firefly
world:
  bounds: {min: [-5, -5, 0], max: [10, 10, 8]}
agents:
  - {name: d1, start: [0, 0, 1], goal: [6, 4, 3]}
controller: {type: tracking, dt: 0.1, horizon: 20}
simulation: {rate: 1000, seed: 1}
