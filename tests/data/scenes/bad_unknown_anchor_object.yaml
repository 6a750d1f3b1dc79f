format_version: 1
name: bad_unknown_anchor_object
robot:
  urdf: robot.urdf
  initial_joints_deg: [0, 30, 90, 30]
terrain:
  origin: [-5, -5]
  size: [10, 10]
  resolution: 0.5
  features:
    - {type: pile, name: pile, center: [3, 0], radius: 1.5, height: 1.0}
constraints:
  clearance: {type: min_clearance, distance: 0.1}
tasks:
  - name: t
    phases:
      - name: dig
        kind: dig
        goal: {anchor: heap.top, offset: [0, 0, 0.5], psi_deg: 30}
        constraints: [clearance]
