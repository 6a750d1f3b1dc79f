# Loading over a wall: truck_loading's pile and truck with a concrete retaining wall standing in
# the swing arc between them, so the loaded bucket cannot swing across at the height it carries
# over the rim: it must lift over the wall and come down to the truck, and the return must cross
# it again. Issue 22's "loading over a wall" family: an obstacle that no straight joint-space
# swing clears, where truck_loading and trench_digging let every baseline's leg be one segment.
# Format: scenes/README.md.
format_version: 1
name: wall_loading
description: >-
  Dig from a pile in front of the machine and load a truck at about -90 deg of swing over a
  2.8 m retaining wall that stands radially across the swing arc at -50 deg.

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
    - {type: pile, name: pile, center: [7.5, 0], radius: 2.5, height: 1.2}

truck:
  name: truck
  pose: {xyz: [0.5, -6.5, 0], rpy_deg: [0, 0, -90]}
  bed: {length: 5.0, width: 2.4, floor_height: 1.6, wall_height: 0.9, wall_thickness: 0.1}
  cab: {length: 2.0, width: 2.4, height: 3.0, gap: 0.3}

obstacles:
  # A retaining wall 0.4 m thick and 2.8 m high along the radial line at -50 deg of swing, from
  # 3.5 m to 9.5 m out: every swing from the pile (0 deg) to the truck (-86 deg) crosses it.
  # Site infrastructure: a site laid out for a smaller machine (scaled_to_machine) builds it
  # smaller, as it does the truck.
  - {name: wall, category: wall, shape: box, size: [6.0, 0.4, 2.8],
     pose: {xyz: [4.18, -4.98, 1.4], rpy_deg: [0, 0, -50]}, scales_with_site: true}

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
  no_cab: {type: no_go_zone, min: [-1.0, -11.6, 0.0], max: [2.0, -9.0, 3.5]}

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
        via:   # lift while swinging towards the wall, over its top (2.8 m) at -50 deg
          - {anchor: robot.base, offset: [4.6, -2.1, 4.2], psi_deg: 10}
          - {anchor: wall.top, offset: [-0.6, 0.7, 1.5], psi_deg: 10}
        goal: {anchor: truck.rim_center, offset: [0, 0.8, 1.1], psi_deg: 0}
        constraints: [bucket_level, clearance, no_cab]
      - name: dump
        kind: dump
        loaded: true
        goal: {anchor: truck.rim_center, offset: [0, -1.4, -0.25], psi_deg: 115}
        constraints: [clearance, no_cab]
      - name: return
        kind: return
        loaded: false
        via:   # out of the bed, then back over the wall
          - {anchor: truck.rim_center, offset: [0, -0.6, 1.5], psi_deg: 100}
          - {anchor: wall.top, offset: [-0.6, 0.7, 1.6], psi_deg: 30}
        goal: {anchor: pile.top, offset: [0.5, 0, 1.0], psi_deg: 100}
        constraints: [clearance, no_cab]
