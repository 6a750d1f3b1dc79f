# The wall_loading site (../wall_loading.yaml: terrain, truck, obstacles, sensors, constraints, tasks) worked by
# the 36 t excavator (../robots/excavator_36t.urdf). Its start is the shipped robot's, carried
# over by the tip pose (no initial_joints_deg: the same tip position and psi). Format:
# scenes/README.md, "Another robot on a site".
format_version: 1
name: wall_loading-excavator_36t
site: ../wall_loading.yaml
robot:
  urdf: ../robots/excavator_36t.urdf
