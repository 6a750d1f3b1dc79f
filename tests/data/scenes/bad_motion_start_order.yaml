format_version: 1
name: bad_motion_start_order
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
terrain:
  origin: [-5, -5]
  size: [10, 10]
  resolution: 0.5
obstacles:
  - {name: worker, shape: cylinder, radius: 0.3, length: 1.8, pose: {xyz: [0, 3, 0.9]},
     motion: {to: [3, 0, 0.9], speed_mps: 1.2, start_s: {min: 4, max: 2}}}
