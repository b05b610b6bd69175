version: 1
name: crossing-pair
description: Two Crazyflies 1.6 m apart swap places (a test mission of `swarmpc bench missions`).
duration: 10
goal_tolerance: 0.1
vehicle: crazyflie
world:
  bounds: {min: [-1.5, -1.5, 0.2], max: [1.5, 1.5, 2.2]}
agents:
  - {name: cf1, start: [-0.8, 0, 1.2], goal: [0.8, 0.1, 1.2]}
  - {name: cf2, start: [0.8, 0, 1.2], goal: [-0.8, -0.1, 1.2]}
controller: {type: orca-mpc, dt: 0.1, horizon: 20}
simulation: {rate: 1000, seed: 1}
