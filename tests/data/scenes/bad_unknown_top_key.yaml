format_version: 1
name: bad_unknown_top_key
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
terrain:
  origin: [-5, -5]
  size: [10, 10]
  resolution: 0.5
obstacle:
  - {name: box, shape: box, size: [1, 1, 1], pose: {xyz: [0, 3, 0.5]}}
