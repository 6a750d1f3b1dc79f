# The baselines' dig: sampling and search planners planned through the phase's operator via
# points, one solve per leg (planners/planner.h solve_phase, the default), against the same
# planners going straight to the dig's goal (`via_points: false`, how every baseline planned
# before the legs: its dig stayed above the soil and ended with an empty bucket). dmp is the
# reference of the same run. `bench/run scenes/experiments/baseline-via-points.yaml`; the
# committed summary is in results/baseline-via-points/.
name: baseline-via-points
description: >-
  Baselines through the dig's via points (legs) vs straight to its goal: rrtconnect,
  rrtconnect-constrained and astar-constrained, each both ways; dmp as the reference.
scenes: [truck_loading.yaml, trench_digging.yaml, cluttered_site.yaml]
planners:
  - dmp
  - rrtconnect
  - {name: rrtconnect, label: rrtconnect-straight, params: {via_points: "0"}}
  - rrtconnect-constrained
  - {name: rrtconnect-constrained, label: rrtconnect-constrained-straight, params: {via_points: "0"}}
  - astar-constrained
  - {name: astar-constrained, label: astar-constrained-straight, params: {via_points: "0"}}
collision:
  - {backend: fast-exact, map: oracle, resolution: 0.1}  # answers as the exact scene, faster (README: Speed)
dig: [soil]            # the bucket starts empty and cuts the dig site's soil (as paper.yaml)
seeds: {first: 1, count: 5}
time_limit: 60         # per phase [s], wall clock: only the safety net of the budget below
budget: {checks: 1000000, cpu_s: 30}  # per phase: the load-independent limits that decide results
hydraulics: [false]
perturbation:
  truck: {distribution: gaussian, xy_m: 0.15, yaw_deg: 3}
  pile: {distribution: uniform, xy_m: 0.3, height_m: 0.1}
  obstacles: {distribution: gaussian, xy_m: 0.1, yaw_deg: 5}
limits: {memory_mb: 4096}
