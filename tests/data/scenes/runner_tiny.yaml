# A small variant of scenes/truck_loading.yaml for the experiment runner's tests (tests/bench):
# the same machine, pile, truck and sensors on a coarser terrain grid, and a short two-phase task
# (reach over the pile, come back), so a trial takes a second or two.
# Format: scenes/README.md. Lengths in metres, angles in degrees.
format_version: 1
name: runner_tiny
description: >-
  Short reach over the pile and back (runner tests); truck_loading's site on a 0.5 m terrain grid.

robot:
  urdf: ../../../scenes/robots/backhoe.urdf
  base_pose: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}
  initial_joints_deg: [0, 30, 90, 30]   # swing, boom, stick, bucket: tip near (5.1, 0, 2.3)

terrain:
  origin: [-15, -15]
  size: [30, 30]
  resolution: 0.5
  base_height: 0.0
  features:
    - {type: pile, name: pile, center: [7.5, 0], radius: 2.5, height: 1.2}

truck:
  name: truck
  # Bed centre at (0.5, -6.5), backed up to the machine: yaw -90 points the bed's length along
  # the radial direction (r 4.0 .. 9.0 m at about -86 deg of swing) and the cab (+x of the truck
  # frame) away from the machine, so the bucket can carry level near and dump further out.
  pose: {xyz: [0.5, -6.5, 0], rpy_deg: [0, 0, -90]}
  bed: {length: 5.0, width: 2.4, floor_height: 1.6, wall_height: 0.9, wall_thickness: 0.1}
  cab: {length: 2.0, width: 2.4, height: 3.0, gap: 0.3}

sensors:
  lasers:
    - {name: laser_left, mount: {xyz: [0.6, 1.3, 2.2], rpy_deg: [0, 15, 30]},
       beams: 32, steps: 360, vertical_fov_deg: [-30, 10], horizontal_fov_deg: [-90, 90],
       range: [0.5, 40], range_noise_std: 0.02}
    - {name: laser_right, mount: {xyz: [0.6, -1.3, 2.2], rpy_deg: [0, 15, -30]},
       beams: 32, steps: 360, vertical_fov_deg: [-30, 10], horizontal_fov_deg: [-90, 90],
       range: [0.5, 40], range_noise_std: 0.02}
  # OpenCV frame (x right, y down, z forward): rpy [-110, 0, -90] looks forward, 20 deg down.
  # Left of the boom (y = 0.8): on the centre line the boom would sweep through the camera.
  stereo: {name: stereo, mount: {xyz: [1.0, 0.8, 2.4], rpy_deg: [-110, 0, -90]},
           width: 640, height: 480, focal_px: 500, baseline: 0.3, image_noise_std: 2.0,
           num_disparities: 64, block_size: 11, max_range: 15}

constraints:
  clearance: {type: min_clearance, distance: 0.15}

tasks:
  - name: short_reach
    phases:
      - name: dig
        kind: dig
        loaded: false
        goal: {anchor: pile.top, offset: [-1.5, 0, 1.2], psi_deg: 10}
        constraints: [clearance]
      - name: carry
        kind: carry
        loaded: false
        goal: {anchor: robot.base, offset: [5.0, 0.8, 2.3], psi_deg: 0}
        constraints: [clearance]
