# The reproduction of "A Proposed Architecture for Autonomous Operations in Backhoe Machines":
# the paper's DMP planner against the sampling (OMPL RRT, RRTConnect, PRM) and search (A*)
# baselines it argues against, unconstrained and with the bucket-angle band enforced, and the
# way-point interpolation baseline, on the three shipped scenes. Each seed also draws a small
# MotionBenchMaker-style variation of the truck, pile and obstacle poses (the same draw for
# every planner, so the comparison is paired). Planned on the exact scene; paper-perceived.yaml
# is the same comparison on the octree the perception pipeline builds from a 180 deg scan sweep
# of the sensor rig. `bench/run` runs this file (720 trials).
name: paper
description: >-
  DMP (with and without obstacle avoidance) and dgmp vs OMPL RRT / RRTConnect / PRM and A*, unconstrained
  and bucket-constrained, and way-point interpolation, on truck_loading, trench_digging and
  cluttered_site, 20 seeds, exact scene.
scenes: [truck_loading.yaml, trench_digging.yaml, cluttered_site.yaml]
planners:
  - dmp
  - dmp-no-avoidance
  - dgmp                 # the DMP's path repaired by guided RRTConnect (Ye and Alterovitz 2011)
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
  - {backend: fast-exact, map: oracle, resolution: 0.1}  # answers as the exact scene, faster (README: Speed)
seeds: {first: 1, count: 20}
time_limit: 60         # per phase [s], wall clock: only the safety net of the budget below
budget: {checks: 1000000, cpu_s: 30}  # per phase: the load-independent limits that decide results
hydraulics: [false]
dig: [soil]            # the bucket digs the cuttable soil of the dig site (fill factor, volumes)
perturbation:
  truck: {distribution: gaussian, xy_m: 0.15, yaw_deg: 3}
  pile: {distribution: uniform, xy_m: 0.3, height_m: 0.1}
  obstacles: {distribution: gaussian, xy_m: 0.1, yaw_deg: 5}
limits: {memory_mb: 4096}
