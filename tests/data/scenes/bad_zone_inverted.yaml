format_version: 1
name: bad_zone_inverted
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
terrain:
  origin: [-5, -5]
  size: [10, 10]
  resolution: 0.5
constraints:
  zone: {type: no_go_zone, min: [0, 0, 0], max: [1, -1, 1]}
