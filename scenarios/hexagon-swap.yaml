version: 1
name: hexagon-swap
description: Six Fireflies on a 4 m hexagon at 3 m swap to the opposite vertex; all paths meet at the centre.
duration: 30
goal_tolerance: 0.25
vehicle: firefly
world:
  bounds: {min: [-8, -8, 0], max: [8, 8, 8]}
agents:
  - {formation: circle, count: 6, radius: 4, center: [0, 0, 3], swap: antipodal, prefix: d}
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
