format_version: 1
name: bad_site_smaller_than_cell
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
terrain:
  origin: [-5, -5]
  size: [0.2, 10]
  resolution: 0.5
