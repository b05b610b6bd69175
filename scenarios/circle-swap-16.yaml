version: 1
name: circle-swap-16
description: Sixteen Fireflies on a 6 m circle at 3 m swap to the antipodal point; every path crosses the centre.
duration: 45
goal_tolerance: 0.25
vehicle: firefly
world:
  bounds: {min: [-10, -10, 0], max: [10, 10, 8]}
agents:
  - {formation: circle, count: 16, radius: 6, center: [0, 0, 3], swap: antipodal, prefix: d}
controller:
  type: orca-mpc
  dt: 0.1
  horizon: 20
  # The thesis's decentralised prototype values (mission section 2).
  weights:
    Q: [3, 3, 3, 5, 5, 5, 5, 5, 5, 2, 2, 2]
    R: [5, 15, 15, 15]
  limits: {velocity: [1.75, 1.75, 1.5], angle: 1.5, rate: 1.5, input: [5, 2, 2, 2]}
simulation: {rate: 1000, seed: 1}
