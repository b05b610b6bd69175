version: 1
name: single-hover
description: One Firefly takes off from the ground at the origin and holds a hover at 1.5 m.
duration: 15
goal_tolerance: 0.25
vehicle: firefly
world:
  bounds: {min: [-5, -5, 0], max: [5, 5, 5]}
agents:
  - {name: d1, start: [0, 0, 0], goal: [0, 0, 1.5]}
controller: {type: tracking, dt: 0.1, horizon: 20}
simulation: {rate: 1000, seed: 1}
