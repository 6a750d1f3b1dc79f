format_version: 1
name: bad_wrong_type_map
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
terrain:
  origin: [-5, -5]
  size: {x: 10, y: 10}
  resolution: 0.5
