# A map built over the operation (issue 20): the perceived octree from one frame at the start
# pose, after a 180 deg scan sweep, and after the scan with frames fused while the arm works
# (in_loop: each phase planned when it starts, on the map as it stands then), with execution
# monitoring (stop and replan a phase whose rest has become invalid on the updated map), and
# the exact scene's answers (fast-exact) as the reference. The sampling (rrtconnect) and learned
# (dmp) planners on the two scenes with a truck and obstacles, with paper-perceived.yaml's scene
# variation.
#   bench/run scenes/experiments/in-loop.yaml    (60 trials)
name: in-loop
description: >-
  One frame vs a scan sweep vs a scan sweep plus in-loop frames at 1 Hz (without and with
  execution monitoring) on the perceived octree (0.1 m), and the exact scene (fast-exact),
  rrtconnect and dmp on truck_loading and cluttered_site, 3 seeds.
scenes: [truck_loading.yaml, cluttered_site.yaml]
planners: [rrtconnect, dmp]
collision:
  - {backend: octree, map: perceived, resolution: 0.1}
  - {backend: octree, map: perceived, resolution: 0.1, scan: {sweep_deg: 180, frames: 12}}
  - {backend: octree, map: perceived, resolution: 0.1, scan: {sweep_deg: 180, frames: 12},
     in_loop: {hz: 1}}
  - {backend: octree, map: perceived, resolution: 0.1, scan: {sweep_deg: 180, frames: 12},
     in_loop: {hz: 1, monitor: true}}
  - {backend: fast-exact, map: oracle, resolution: 0.1}
seeds: {first: 1, count: 3}
time_limit: 60
budget: {checks: 1000000, cpu_s: 30}
hydraulics: [false]
perturbation:
  truck: {distribution: gaussian, xy_m: 0.15, yaw_deg: 3}
  pile: {distribution: uniform, xy_m: 0.3, height_m: 0.1}
  obstacles: {distribution: gaussian, xy_m: 0.1, yaw_deg: 5}
limits: {memory_mb: 4096}
