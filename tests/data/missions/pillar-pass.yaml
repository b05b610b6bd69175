version: 1
name: pillar-pass
description: Two Crazyflies fly past a pillar side by side (a test mission of `swarmpc bench missions`).
duration: 10
goal_tolerance: 0.1
vehicle: crazyflie
world:
  bounds: {min: [-1.5, -1.5, 0.2], max: [1.5, 1.5, 2.2]}
  obstacles:
    - box: {center: [0, 0, 1.2], size: [0.2, 0.2, 2]}
agents:
  - {name: cf1, start: [-1, 0.5, 1.0], goal: [1, 0.5, 1.0]}
  - {name: cf2, start: [-1, -0.5, 1.4], goal: [1, -0.5, 1.4]}
controller: {type: orca-mpc, dt: 0.1, horizon: 20}
simulation: {rate: 1000, seed: 1}
