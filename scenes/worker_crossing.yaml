# Worker crossing: trench_digging's site and task with a worker who walks into the swing path
# (issue 20: what execution monitoring and reactive avoidance are for). The machine digs the
# trench along +x and carries the spoil to the pile at about 80 deg to the left; the bucket
# leaves the trench 5.3 m out and arrives 6.4 m out, and is low (0.3 to 1.7 m) over the first
# 60 deg of that arc. The worker walks in from beyond the reach (9 m out at 35 deg) towards the
# machine and stands on the arc, 6 m out: in the carry's way. When the walk starts is drawn per
# trial seed. Format: scenes/README.md.
format_version: 1
name: worker_crossing
description: >-
  trench_digging with a worker walking into the swing path (6 m out at 35 deg) at a seeded
  time.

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

obstacles:
  # A worker (r 0.3 m, 1.8 m tall) from (7.37, 5.16) to (4.91, 3.44), 3 m at walking pace
  # (2.5 s). The start, drawn per seed in [1, 8] s of the task (the shipped planners begin the
  # carry 1.5 to 7 s in), brings the worker onto the arc before, during or after the carry
  # passes it. The planners see the worker where it stands before it walks (a planner cannot
  # know the future); so does the scan before the task.
  - {name: worker, category: worker, shape: cylinder, radius: 0.3, length: 1.8,
     pose: {xyz: [7.37, 5.16, 0.9]},
     motion: {path: straight, to: [4.91, 3.44, 0.9], speed_mps: 1.2, start_s: {min: 1, max: 8}}}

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
