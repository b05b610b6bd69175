version: 1
name: cube-demo
description: "Thesis demo 3.3: one Firefly from (0, 0, 0) to (10, 10, 10) around a 4 m cube centred at (5, 5, 5)."
duration: 30
goal_tolerance: 0.25
vehicle: firefly
world:
  bounds: {min: [-5, -5, 0], max: [15, 15, 15]}
  obstacles:
    - box: {center: [5, 5, 5], size: [4, 4, 4], yaw: 0}
agents:
  - {name: d1, start: [0, 0, 0], goal: [10, 10, 10], yaw: 0}
# The thesis's centralised prototype values (mission section 2).
controller:
  type: centralized
  dt: 0.1
  horizon: 20
  discretization: zoh
  time_budget: 0
  weights:
    Q: [3, 3, 3, 1.4, 1.4, 1, 0.1, 0.1, 0.1, 1, 1, 0.1]
    R: [5, 6.5, 6.5, 6.5]
  limits: {velocity: [1.5, 1.5, 0.5], angle: 0.3, rate: 0.5, input: [2, 1, 1, 1]}
simulation:
  rate: 1000
  seed: 1
  rotor_dynamics: true
  drag: false
  wind: {mean: [0, 0, 0], gust_sigma: 0, gust_time_constant: 2}
  noise: {position: 0, velocity: 0, attitude: 0, rate: 0}
