format_version: 1
name: bad_obstacle_shape
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
terrain:
  origin: [-5, -5]
  size: [10, 10]
  resolution: 0.5
obstacles:
  - {name: cone, shape: cone, radius: 0.5, pose: {xyz: [0, 3, 0.5]}}
