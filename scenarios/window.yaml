version: 1
name: window
description: Three Fireflies on each side of a wall swap sides through its one 2 m x 2 m window.
duration: 80
goal_tolerance: 0.25
vehicle: firefly
world:
  bounds: {min: [-8, -7, 0], max: [8, 7, 7]}
  # The wall x = 0 (0.3 m thick) spans the whole flight volume; the window is y in [-1, 1],
  # z in [2, 4]. Every drone's straight line hits the wall (beside, above or below the window),
  # so each must find the window and share it with the drones coming the other way.
  obstacles:
    - box: {center: [0, -4, 3.5], size: [0.3, 6, 7]}   # left of the window
    - box: {center: [0, 4, 3.5], size: [0.3, 6, 7]}    # right of the window
    - box: {center: [0, 0, 1], size: [0.3, 2, 2]}      # below
    - box: {center: [0, 0, 5.5], size: [0.3, 2, 3]}    # above
agents:
  - {name: w1, start: [-5, -3, 2], goal: [5, -3.5, 4]}
  - {name: w2, start: [-5, 0, 5.5], goal: [5, 0.5, 5.5]}
  - {name: w3, start: [-5, 3, 2], goal: [5, 3.5, 1.5]}
  - {name: e1, start: [5, -3, 4.5], goal: [-5, -2.5, 4.5]}
  - {name: e2, start: [5, 0, 1], goal: [-5, 0, 1]}
  - {name: e3, start: [5, 3, 3], goal: [-5, 3.5, 3.5]}
controller:
  type: orca-mpc
  dt: 0.1
  horizon: 20
  weights:
    Q: [3, 3, 3, 5, 5, 5, 5, 5, 5, 2, 2, 2]
    R: [5, 15, 15, 15]
  limits: {velocity: [1.75, 1.75, 1.5], angle: 1.5, rate: 1.5, input: [5, 2, 2, 2]}
simulation: {rate: 1000, seed: 1}
