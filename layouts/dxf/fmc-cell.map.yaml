# Map of the DXF drawing of layouts/fmc-cell.yaml (python -m fleet.layout_import.draw_dxf): which layers and blocks are what.
unit: mm
arc_tolerance_m: 0.005
layout:
  name: fmc-cell-dxf
  description: fmc-cell imported from its DXF floor plan
  clearance_m: 0.1
floor: {layer: FLOOR}
labels: {layer: NAMES}
obstacles:
  - {layer: MACHINES, kind: machine}
  - {layer: FIXTURES, kind: fixture}
  - {layer: PILLARS, kind: pillar}
stations:
  - {block: STATION}
