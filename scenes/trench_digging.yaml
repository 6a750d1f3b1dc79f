# Trench digging: extend a trench in front of the machine (+x) and cast the spoil onto a pile
# at about 80 deg of swing to the left. No truck. Format: scenes/README.md.
format_version: 1
name: trench_digging
description: >-
  Dig a 1.5 m deep trench along +x and dump the spoil on a pile at about 80 deg of swing.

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
    # Floor at z = -1.5 from x = 4.5 to 8.0; 0.2 m wider than the 1.2 m bucket on each side.
    - {type: trench, name: trench, start: [4.5, 0], end: [8.0, 0], width: 1.6, depth: 1.5}
    # The spoil heap, 10 m^3 (the trench's 8.4 m^3 of bank soil, loose): 7 m across, 0.8 m high,
    # at 81 deg of swing, centred where the dump's soil lands (`scene check` predicts it from the
    # bucket; it pours back towards the machine, 0 to 3 m in from the bucket's rim).
    - {type: pile, name: spoil, center: [1.0, 6.2], radius: 3.5, height: 0.8}
    # A bank behind the machine rising to 0.9 m at the site's back edge.
    - {type: slope, name: bank, min: [-15, -15], max: [-6, 15], direction: [-1, 0], grade: 0.1}

sensors:
  lasers:
    - {name: laser_left, mount: {xyz: [0.6, 1.3, 2.2], rpy_deg: [0, 15, 30]},
       beams: 32, steps: 360, vertical_fov_deg: [-30, 10], horizontal_fov_deg: [-90, 90],
       range: [0.5, 40], range_noise_std: 0.02}
    - {name: laser_right, mount: {xyz: [0.6, -1.3, 2.2], rpy_deg: [0, 15, -30]},
       beams: 32, steps: 360, vertical_fov_deg: [-30, 10], horizontal_fov_deg: [-90, 90],
       range: [0.5, 40], range_noise_std: 0.02}
  stereo: {name: stereo, mount: {xyz: [1.0, 0.8, 2.4], rpy_deg: [-110, 0, -90]},
           width: 640, height: 480, focal_px: 500, baseline: 0.3, image_noise_std: 2.0,
           num_disparities: 64, block_size: 11, max_range: 15}

constraints:
  # Level or curled, never tipped forward: psi in [-10, 30] deg. The dig ends curled (25 deg),
  # the carry arrives level (0 deg); uncurling past -10 deg would spill over the cutting edge.
  bucket_level: {type: bucket_angle_band, psi_ref_deg: 10, tolerance_deg: 20}
  clearance: {type: min_clearance, distance: 0.15}

tasks:
  - name: trench_digging
    phases:
      - name: dig
        kind: dig
        loaded: false
        via:
          - {anchor: trench.end, offset: [-0.5, 0, 2.0], psi_deg: 90}   # above the far end
          - {anchor: trench.end, offset: [-0.7, 0, -0.2], psi_deg: 90}  # 0.2 m into the floor
          - {anchor: trench.end, offset: [-2.2, 0, -0.3], psi_deg: 60}   # drag along the floor
        goal: {anchor: trench.center, offset: [-0.95, 0, 2.3], psi_deg: 25}  # curled, out of it
        constraints: [clearance]
      - name: carry
        kind: carry
        loaded: true
        # Level carry is only possible within about 6.5 m of the swing axis: arrive at 6.4 m.
        goal: {anchor: spoil.top, offset: [0, 0.1, 2.2], psi_deg: 0}
        constraints: [bucket_level, clearance]
      - name: dump
        kind: dump
        loaded: true
        # Beyond the heap's centre and high: the only place the shipped limits open the bucket to
        # 120 deg (8 deg inside them); the spoil pours back towards the machine onto the heap
        # (`scene check` says where it lands).
        goal: {anchor: spoil.top, offset: [0, 1.2, 2.7], psi_deg: 120}
        constraints: [clearance]
      - name: return
        kind: return
        loaded: false
        goal: {anchor: trench.end, offset: [-0.5, 0, 2.0], psi_deg: 90}
        constraints: [clearance]
