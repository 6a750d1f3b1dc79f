# A moving obstacle (issue 20): on worker_crossing a worker walks onto the carry's swing arc at a
# time drawn per seed. In the loop (frames at 1 Hz fused into the scan's perceived octree), with
# the execution monitor (stop and replan the executing phase when its rest becomes invalid on
# the updated map) and without it (each phase planned when it starts, then executed blind).
# result.json's "moving_obstacles" records, per trial, the worker's start, the monitor's stops
# and replans for it, the arm's nearest approach and whether the arm executed through it.
#   bench/run scenes/experiments/worker-crossing.yaml    (36 trials)
name: worker-crossing
description: >-
  A worker walking into the swing path at a seeded time: in-loop perception at 1 Hz with and
  without execution monitoring, rrtconnect, rrtconnect-constrained and dmp, 6 seeds.
scenes: [worker_crossing.yaml]
planners: [rrtconnect, rrtconnect-constrained, dmp]
collision:
  - {backend: octree, map: perceived, resolution: 0.1, scan: {sweep_deg: 180, frames: 12},
     in_loop: {hz: 1}}
  - {backend: octree, map: perceived, resolution: 0.1, scan: {sweep_deg: 180, frames: 12},
     in_loop: {hz: 1, monitor: true}}
seeds: {first: 1, count: 6}
time_limit: 60
budget: {checks: 1000000, cpu_s: 30}
hydraulics: [false]
limits: {memory_mb: 4096}
