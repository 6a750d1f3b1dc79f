# Every key of the scene format, with values chosen so that anchors and heights are easy to
# check by hand (see tests/scene/scene_loader_test.cpp). Also uses a YAML alias (&mount / *mount).
format_version: 1
name: valid_full
description: Every key of the scene format.
robot:
  urdf: ../urdf/backhoe.urdf
  base_pose: {xyz: [1, 2, 0.5], rpy_deg: [0, 0, 90]}
  initial_joints_deg: [10, 20, 30, 40]
terrain:
  origin: [-10, -8]
  size: [20, 16]
  resolution: 0.25
  base_height: 0.5
  features:
    - {type: pile, name: heap, center: [5, 0], radius: 2.0, height: 1.5}
    - {type: trench, name: ditch, start: [-6, -4], end: [-2, -4], width: 1.0, depth: 1.2}
    - {type: slope, name: ramp, min: [-9, 3], max: [-3, 7], direction: [1, 0], grade: 0.2}
truck:
  name: hauler
  pose: {xyz: [0, -5, 0.5], rpy_deg: [0, 0, 90]}
  bed: {length: 4.0, width: 2.0, floor_height: 1.5, wall_height: 1.0, wall_thickness: 0.2}
  cab: {length: 1.5, width: 1.8, height: 2.8, gap: 0.4}
obstacles:
  - {name: crate, category: box, shape: box, size: [1, 2, 3], pose: {xyz: [6, 5, 2.0]}}
  - name: pipe
    shape: cylinder
    radius: 0.25
    length: 4.0
    pose: {xyz: [-5, 6, 3.0], rpy_deg: [90, 0, 0]}
  - {name: ball, category: marker, shape: sphere, radius: 0.5, pose: {xyz: [0, 6, 1.0]}}
sensors:
  lasers:
    - name: laser_left
      mount: &mount {xyz: [0.6, 1.3, 2.2], rpy_deg: [0, 15, 0]}
      beams: 16
      steps: 90
      vertical_fov_deg: [-30, 10]
      horizontal_fov_deg: [-90, 90]
      range: [0.5, 40]
      range_noise_std: 0.02
    - name: laser_copy
      mount: *mount
      beams: 8
      steps: 45
      vertical_fov_deg: [-20, 20]
      horizontal_fov_deg: [-180, 180]
      range: [0, 30]
  stereo:
    mount: {xyz: [1.0, 0.8, 2.4], rpy_deg: [-110, 0, -90]}
    width: 320
    height: 240
    focal_px: 250
    baseline: 0.25
    max_range: 12
constraints:
  level: {type: bucket_angle_band, psi_ref_deg: 5, tolerance_deg: 10}
  clear: {type: min_clearance, distance: 0.2}
  keep_out: {type: no_go_zone, min: [-1, -7, 0], max: [1, -3, 4]}
tasks:
  - name: load
    phases:
      - name: dig
        kind: dig
        via:
          - {anchor: heap.top, offset: [0.5, 0, 1.0], psi_deg: 100}
          - {anchor: heap.base, psi_deg: 90}
        goal: {anchor: heap.top, offset: [-1, 0, 0.2], psi_deg: 25}
        constraints: [clear]
      - name: carry
        kind: carry
        goal: {anchor: hauler.rim_center, offset: [0, 0, 1], psi_deg: 0}
        constraints: [level, clear, keep_out]
      - name: dump
        kind: dump
        loaded: false
        goal: {anchor: hauler.bed_center, offset: [0, 0, 2], psi_deg: 160}
      - name: back
        kind: return
        goal: {anchor: robot.base, offset: [5, 0, 2], psi_deg: 90}
  - name: inspect
    phases:
      - name: look
        kind: carry
        loaded: false
        via:
          - {anchor: ditch.start, psi_deg: 90}
          - {anchor: ditch.end, psi_deg: 90}
          - {anchor: ditch.center, psi_deg: 90}
          - {anchor: pipe.center, psi_deg: 0}
          - {anchor: pipe.top, psi_deg: 0}
          - {anchor: ball.top, psi_deg: 0}
          - {anchor: hauler.cab_top, psi_deg: 0}
        goal: {anchor: crate.top, psi_deg: 0}
