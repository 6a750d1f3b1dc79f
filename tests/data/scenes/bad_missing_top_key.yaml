format_version: 1
name: bad_missing_top_key
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
