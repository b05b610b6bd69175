version: 1
name: forest
description: Eight Fireflies cross a field of twelve pillars (boxes, rotated boxes, hulls) in two perpendicular streams.
duration: 50
goal_tolerance: 0.25
vehicle: firefly
world:
  bounds: {min: [-10, -10, 0], max: [10, 10, 6]}
  obstacles:
    - box: {center: [-4, -4, 3], size: [1, 1, 6]}
    - box: {center: [0, -4.5, 3], size: [1.2, 0.8, 6], yaw: 0.5}
    - box: {center: [4, -3.5, 3], size: [1, 1, 6]}
    - hull: {vertices: [[-2.8, -1.8, 0], [-1.2, -1.8, 0], [-2, -0.4, 0], [-2.8, -1.8, 6], [-1.2, -1.8, 6], [-2, -0.4, 6]]}
    - box: {center: [2, -1.5, 3], size: [1.4, 1.4, 6], yaw: 0.8}
    - box: {center: [-4.5, 0.5, 3], size: [0.8, 1.6, 6]}
    - box: {center: [0, 0.5, 3], size: [1.2, 1.2, 6]}
    - hull: {vertices: [[3.5, 0, 0], [5, 0.5, 0], [4, 1.8, 0], [4.2, 0.8, 5]]}
    - box: {center: [-2, 3, 3], size: [1, 1, 6], yaw: 0.3}
    - box: {center: [2, 3.5, 3], size: [1, 1.4, 6]}
    - box: {center: [-4.5, 4.5, 3], size: [1, 1, 6]}
    - box: {center: [4.5, 4.5, 3], size: [1.2, 0.8, 6], yaw: -0.4}
agents:
  # West to east and back, at two heights.
  - {name: we1, start: [-8.5, -2.5, 2], goal: [8.5, -2.5, 2]}
  - {name: we2, start: [-8.5, 2, 3], goal: [8.5, 2, 3]}
  - {name: ew1, start: [8.5, -1, 2.5], goal: [-8.5, -1, 2.5]}
  - {name: ew2, start: [8.5, 3, 2], goal: [-8.5, 3, 2]}
  # South to north and back.
  - {name: sn1, start: [-3, -8.5, 2], goal: [-3, 8.5, 2]}
  - {name: sn2, start: [1, -8.5, 3], goal: [1, 8.5, 3]}
  - {name: ns1, start: [-1, 8.5, 2.5], goal: [-1, -8.5, 2.5]}
  - {name: ns2, start: [3, 8.5, 2], goal: [3, -8.5, 2]}
controller:
  type: orca-mpc
  dt: 0.1
  horizon: 20
  weights:
    Q: [3, 3, 3, 5, 5, 5, 5, 5, 5, 2, 2, 2]
    R: [5, 15, 15, 15]
  limits: {velocity: [1.75, 1.75, 1.5], angle: 1.5, rate: 1.5, input: [5, 2, 2, 2]}
simulation: {rate: 1000, seed: 1}
