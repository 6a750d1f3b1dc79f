# Issue 22's new site families, on seeds the planners' defaults were never tuned on (1001 on;
# every default was set on seeds 1 to 20 of paper.yaml's three scenes): loading over a
# retaining wall that stands across the swing arc (wall_loading) and top loading from a bench
# onto a truck 2 m below (bench_loading). MotionBenchMaker-style variation: besides the truck
# and pile noise of paper.yaml, the wall moves up to 0.5 m along x and y and turns up to 10 deg in the swing
# arc (its via points, anchored on it, move with it). Exact scene, soil dig, as paper.yaml.
#   bench/run scenes/experiments/sites.yaml    (240 trials)
name: sites
description: >-
  The paper's planners on the held-out site families wall_loading and bench_loading (scenes
  first used here), seeds 1001 to 1010, with the obstacles moved in the swing arc, exact scene,
  soil dig.
scenes: [wall_loading.yaml, bench_loading.yaml]
planners:
  - dmp
  - dmp-no-avoidance
  - dgmp
  - rrt
  - rrtconnect
  - prm
  - astar
  - rrt-constrained
  - rrtconnect-constrained
  - prm-constrained
  - astar-constrained
  - interpolation
collision:
  - {backend: fast-exact, map: oracle, resolution: 0.1}
seeds: {first: 1001, count: 10}
time_limit: 60
budget: {checks: 1000000, cpu_s: 30}
hydraulics: [false]
dig: [soil]
perturbation:
  truck: {distribution: gaussian, xy_m: 0.15, yaw_deg: 3}
  pile: {distribution: uniform, xy_m: 0.3, height_m: 0.1}
  obstacles: {distribution: uniform, xy_m: 0.5, yaw_deg: 10}
limits: {memory_mb: 4096}
