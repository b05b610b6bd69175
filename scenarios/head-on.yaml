version: 1
name: head-on
description: Two lines of three Fireflies 10 m apart fly through each other head-on (the thesis prototype's goals).
duration: 30
goal_tolerance: 0.25
vehicle: firefly
world:
  bounds: {min: [-8, -8, 0], max: [8, 8, 8]}
agents:
  - {name: d1, start: [-3, 5, 3], goal: [-3, -5, 3]}
  - {name: d2, start: [0, 5, 3], goal: [0, -5, 3]}
  - {name: d3, start: [3, 5, 3], goal: [3, -5, 3]}
  - {name: d4, start: [3, -5, 3], goal: [3, 5, 3]}
  - {name: d5, start: [0, -5, 3], goal: [0, 5, 3]}
  - {name: d6, start: [-3, -5, 3], goal: [-3, 5, 3]}
controller:
  type: orca-mpc  # thesis ch. 4; `--set controller.type=centralized` flies them with ch. 3
  dt: 0.1
  horizon: 20
  # The thesis's decentralised prototype values (mission section 2).
  weights:
    Q: [3, 3, 3, 5, 5, 5, 5, 5, 5, 2, 2, 2]
    R: [5, 15, 15, 15]
  limits: {velocity: [1.75, 1.75, 1.5], angle: 1.5, rate: 1.5, input: [5, 2, 2, 2]}
simulation: {rate: 1000, seed: 1}
