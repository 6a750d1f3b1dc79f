format_version: 1
name: bad_trench_narrow
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
terrain:
  origin: [-5, -5]
  size: [10, 10]
  resolution: 0.5
  features:
    - type: trench
      name: slot
      start: [2, 0]
      end: [4, 0]
      width: 0.2
      depth: 1.0
