format_version: 1
name: bad_integer
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
terrain:
  origin: [-5, -5]
  size: [10, 10]
  resolution: 0.5
sensors:
  lasers:
    - name: laser_left
      mount: {xyz: [0.6, 1.3, 2.2], rpy_deg: [0, 15, 30]}
      beams: 32.5
      steps: 360
      vertical_fov_deg: [-30, 10]
      horizontal_fov_deg: [-90, 90]
      range: [0.5, 40]
