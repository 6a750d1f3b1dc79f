# The bench_loading site (../bench_loading.yaml) laid out for the compact backhoe (../robots/compact_backhoe.urdf,
# about half the reach of backhoe.urdf): the whole site scaled about the swing axis by the ratio
# of the two reaches (positions, heights, the terrain features, the truck, goal and via offsets);
# obstacles keep their size. The start is the shipped robot's carried over by the tip pose.
# Format: scenes/README.md, "Another robot on a site".
format_version: 1
name: bench_loading-compact_backhoe
site: ../bench_loading.yaml
layout: scaled_to_machine
robot:
  urdf: ../robots/compact_backhoe.urdf
