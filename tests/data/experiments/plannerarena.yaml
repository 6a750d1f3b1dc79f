# A small experiment whose results.db and .log files the Planner Arena and OMPL parser tests
# read (tests/bench/CMakeLists.txt): an OMPL planner with path simplification and a
# non-sampling planner on two scenes (two experiments, listed out of alphabetical order as
# paper.yaml's are, so the logs' order matters), one seed, planned and checked but not executed
# (execution success false, execution figures 0), so the fixture takes seconds.
name: plannerarena
scenes: [../../../scenes/truck_loading.yaml, ../../../scenes/cluttered_site.yaml]
planners:
  - rrtconnect
  - interpolation
collision:
  - {backend: exact}
seeds: [1]
time_limit: 10
hydraulics: [false]
execute: false
perturbation:
  truck: {distribution: gaussian, xy_m: 0.15, yaw_deg: 3}
limits: {memory_mb: 4096}
