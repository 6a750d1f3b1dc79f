# Truck loading: the default scene. The machine digs from a soil pile in front of it (+x) and
# loads a rear-dump truck parked beside it (about -90 deg of swing). The truck's cab points
# away from the pile (-x), so the loaded bucket never has to pass over it.
# Format: scenes/README.md. Lengths in metres, angles in degrees.
format_version: 1
name: truck_loading
description: >-
  Dig from a soil pile in front of the machine and load a truck parked at about -90 deg of swing.

robot:
  urdf: robots/backhoe.urdf
  base_pose: {xyz: [0, 0, 0], rpy_deg: [0, 0, 0]}
  initial_joints_deg: [0, 30, 90, 30]   # swing, boom, stick, bucket: tip near (5.1, 0, 2.3)

terrain:
  origin: [-15, -15]
  size: [30, 30]
  resolution: 0.2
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
  # Level or curled, never tipped forward: psi in [-10, 30] deg. The dig ends curled (25 deg),
  # the carry arrives level (0 deg); uncurling past -10 deg would spill over the cutting edge.
  bucket_level: {type: bucket_angle_band, psi_ref_deg: 10, tolerance_deg: 20}
  clearance: {type: min_clearance, distance: 0.15}
  # The truck's cab (x -0.7 .. 1.7, y -11.3 .. -9.3, up to 3.0 m) with a 0.3 to 0.5 m margin.
  no_cab: {type: no_go_zone, min: [-1.0, -11.6, 0.0], max: [2.0, -9.0, 3.5]}

tasks:
  - name: truck_loading
    phases:
      - name: dig
        kind: dig
        loaded: false
        via:
          - {anchor: pile.top, offset: [0.5, 0, 1.0], psi_deg: 100}    # above the far side, teeth down
          - {anchor: pile.top, offset: [0.3, 0, -0.3], psi_deg: 100}   # penetrate 0.27 m
          - {anchor: pile.top, offset: [-1.0, 0, -0.5], psi_deg: 60}   # drag toward the machine
        goal: {anchor: pile.top, offset: [-1.5, 0, 0.6], psi_deg: 25}  # curled, out of the pile
        constraints: [clearance]
      - name: carry
        kind: carry
        loaded: true
        via:   # lift while swinging, so the bucket clears the truck's near wall (rim 2.5 m)
          - {anchor: robot.base, offset: [5.4, -3.1, 3.8], psi_deg: 10}
        goal: {anchor: truck.rim_center, offset: [0, 0.8, 1.1], psi_deg: 0}   # level, 1.1 m above the rim
        constraints: [bucket_level, clearance, no_cab]
      - name: dump
        kind: dump
        loaded: true
        # Opening the bucket (boom and stick nearly still) swings the tip 2 m out and 1.4 m down
        # into the bed. The shipped bucket range (150 deg) allows psi 115 from a level carry.
        goal: {anchor: truck.rim_center, offset: [0, -1.4, -0.25], psi_deg: 115}
        constraints: [clearance, no_cab]
      - name: return
        kind: return
        loaded: false
        via:   # out of the bed first: the rim is 2.5 m high
          - {anchor: truck.rim_center, offset: [0, -0.6, 1.5], psi_deg: 100}
        goal: {anchor: pile.top, offset: [0.5, 0, 1.0], psi_deg: 100}
        constraints: [clearance, no_cab]
