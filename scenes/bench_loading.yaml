# Loading from a bench: the machine stands on a bench, digs a pile on it, and loads a truck parked
# on the haul road 2 m below, beside the bench's face (a quarry's top loading). The bucket dumps
# below the machine's own tracks and crosses the bench edge on every carry and return. Issue 22's
# "loading from a bench" family. Format: scenes/README.md.
format_version: 1
name: bench_loading
description: >-
  Dig from a pile on a bench and top-load a truck parked on the haul road 2 m below, at about
  -90 deg of swing.

robot:
  urdf: robots/backhoe.urdf
  base_pose: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}
  initial_joints_deg: [0, 30, 90, 30]

terrain:
  origin: [-15, -15]
  size: [30, 30]
  resolution: 0.2
  base_height: 0.0
  features:
    - {type: pile, name: pile, center: [7.5, 0.5], radius: 2.5, height: 1.2}
    # The haul road: 2 m below the bench, 9.4 m wide (y -13.0 .. -3.6), its vertical face 3.6 m
    # from the swing axis.
    - {type: trench, name: road, start: [-14, -8.3], end: [14, -8.3], width: 9.4, depth: 2.0}

truck:
  name: truck
  # On the road (z = -2), backed up to the bench face: the bed's length radial (r 4.3 .. 9.3 m).
  pose: {xyz: [0.5, -6.8, -2.0], rpy_deg: [0, 0, -90]}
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
  bucket_level: {type: bucket_angle_band, psi_ref_deg: 10, tolerance_deg: 20}
  clearance: {type: min_clearance, distance: 0.15}
  # The cab (x -0.7 .. 1.7, y -11.6 .. -9.6, up to 1.0 m) with a 0.3 to 0.5 m margin.
  no_cab: {type: no_go_zone, min: [-1.0, -11.9, -2.0], max: [2.0, -9.3, 1.5]}

tasks:
  - name: truck_loading
    phases:
      - name: dig
        kind: dig
        loaded: false
        via:
          - {anchor: pile.top, offset: [0.5, 0, 1.0], psi_deg: 100}
          - {anchor: pile.top, offset: [0.3, 0, -0.3], psi_deg: 100}
          - {anchor: pile.top, offset: [-1.0, 0, -0.5], psi_deg: 60}
        goal: {anchor: pile.top, offset: [-1.5, 0, 0.6], psi_deg: 25}
        constraints: [clearance]
      - name: carry
        kind: carry
        loaded: true
        via:   # over the bench edge (y = -3.6) well above it, then down towards the rim
          - {anchor: robot.base, offset: [4.4, -3.3, 2.4], psi_deg: 10}
        goal: {anchor: truck.rim_center, offset: [0, 0.8, 1.1], psi_deg: 0}
        constraints: [bucket_level, clearance, no_cab]
      - name: dump
        kind: dump
        loaded: true
        goal: {anchor: truck.rim_center, offset: [0, -1.0, -0.25], psi_deg: 104}
        constraints: [clearance, no_cab]
      - name: return
        kind: return
        loaded: false
        via:
          - {anchor: truck.rim_center, offset: [0, -0.6, 1.5], psi_deg: 100}
        goal: {anchor: pile.top, offset: [0.5, 0, 1.0], psi_deg: 100}
        constraints: [clearance, no_cab]
