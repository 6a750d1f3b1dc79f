format_version: 1
name: bad_missing_key
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
terrain:
  origin: [-5, -5]
  size: [10, 10]
  resolution: 0.5
truck:
  pose: {xyz: [0, -3, 0]}
  bed:
    width: 2.4
    floor_height: 1.6
    wall_height: 0.9
  cab: {length: 2.0, width: 2.4, height: 3.0}
