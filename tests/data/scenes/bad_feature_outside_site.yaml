format_version: 1
name: bad_feature_outside_site
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
terrain:
  origin: [-5, -5]
  size: [10, 10]
  resolution: 0.5
  features:
    - {type: pile, name: pile, center: [30, 0], radius: 1.5, height: 1.0}
