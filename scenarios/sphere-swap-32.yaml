version: 1
name: sphere-swap-32
description: Thirty-two Fireflies on a 6 m sphere (Fibonacci lattice) swap to the antipodal point through its centre.
duration: 60
goal_tolerance: 0.25
vehicle: firefly
world:
  bounds: {min: [-10, -10, 0], max: [10, 10, 15]}
agents:
  - {formation: sphere, count: 32, radius: 6, center: [0, 0, 7.5], swap: antipodal, prefix: d}
controller:
  type: orca-mpc
  dt: 0.1
  horizon: 20
  weights:
    Q: [3, 3, 3, 5, 5, 5, 5, 5, 5, 2, 2, 2]
    R: [5, 15, 15, 15]
  limits: {velocity: [1.75, 1.75, 1.5], angle: 1.5, rate: 1.5, input: [5, 2, 2, 2]}
simulation: {rate: 1000, seed: 1}
