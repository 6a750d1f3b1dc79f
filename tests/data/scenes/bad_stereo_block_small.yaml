format_version: 1
name: bad_stereo_block_small
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
terrain:
  origin: [-5, -5]
  size: [10, 10]
  resolution: 0.5
sensors:
  stereo:
    mount: {xyz: [1.0, 0.8, 2.4], rpy_deg: [-110, 0, -90]}
    width: 640
    height: 480
    focal_px: 500
    baseline: 0.3
    num_disparities: 64
    block_size: 3
    max_range: 15
