version: 1
name: triangle-teams
description: Two teams of three Fireflies in triangles 8 m apart swap places, flying head-on in pairs.
duration: 30
goal_tolerance: 0.25
vehicle: firefly
world:
  bounds: {min: [-8, -8, 0], max: [8, 8, 8]}
# Team a: triangle of circumradius 1.5 m around (-4, 0, 3); team b: its mirror image in x.
agents:
  - {name: a1, start: [-2.5, 0, 3], goal: [2.5, 0, 3]}
  - {name: a2, start: [-4.75, 1.299038, 3], goal: [4.75, 1.299038, 3]}
  - {name: a3, start: [-4.75, -1.299038, 3], goal: [4.75, -1.299038, 3]}
  - {name: b1, start: [2.5, 0, 3], goal: [-2.5, 0, 3]}
  - {name: b2, start: [4.75, 1.299038, 3], goal: [-4.75, 1.299038, 3]}
  - {name: b3, start: [4.75, -1.299038, 3], goal: [-4.75, -1.299038, 3]}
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
