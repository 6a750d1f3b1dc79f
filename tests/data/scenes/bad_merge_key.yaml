format_version: 1
name: bad_merge_key
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
terrain:
  origin: [-5, -5]
  size: [10, 10]
  resolution: 0.5
  features:
    - &pile {type: pile, name: pile, center: [3, 0], radius: 1.5, height: 1.0}
    - {<<: *pile, name: second_pile}
