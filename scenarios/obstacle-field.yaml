version: 1
name: obstacle-field
description: Four Fireflies swap ends in head-on pairs through a field of boxes, a rotated box and a pyramid (hull) around a central pillar.
duration: 35
goal_tolerance: 0.25
vehicle: firefly
world:
  bounds: {min: [-8, -8, 0], max: [8, 8, 6]}
  # The two paths (y = x/3 and y = -x/3) cross inside the pillar; each is flown by two drones
  # in opposite directions.
  obstacles:
    - box: {center: [0, 0, 2], size: [1.5, 1.5, 4]}
    - box: {center: [-3.5, -2.6, 1.5], size: [2, 1, 3], yaw: 0.4}
    - box: {center: [-3, 3.6, 2], size: [1, 1, 4]}
    - box: {center: [3.2, -3.5, 1], size: [1.2, 1.2, 2]}
    - hull: {vertices: [[2.6, 2.0, 0], [4.4, 2.0, 0], [3.5, 3.6, 0], [3.5, 2.5, 3.5]]}
agents:
  - {name: d1, start: [-6, -2, 2], goal: [6, 2, 2]}
  - {name: d2, start: [-6, 2, 2], goal: [6, -2, 2]}
  - {name: d3, start: [6, -2, 2], goal: [-6, 2, 2]}
  - {name: d4, start: [6, 2, 2], goal: [-6, -2, 2]}
controller:
  type: centralized
  dt: 0.1
  horizon: 20
simulation: {rate: 1000, seed: 1}
