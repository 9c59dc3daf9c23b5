# The cell of fmc-cell.yaml with the speed zones of a shop floor where people work beside the
# AGVs (see the zones below). Everything else is the same as fmc-cell.yaml.
name: fmc-cell-zones
description: The fmc-cell with speed zones at its conveyor docks and on a walkway
bounds: [0, 0, 60, 37]
clearance_m: 0.1
obstacles:
  - {name: M1, kind: machine, polygon: [[13, 23.5], [17, 23.5], [17, 27], [13, 27]]}
  - {name: M2, kind: machine, polygon: [[23, 23.5], [27, 23.5], [27, 27], [23, 27]]}
  - {name: M3, kind: machine, polygon: [[33, 23.5], [37, 23.5], [37, 27], [33, 27]]}
  - {name: M4, kind: machine, polygon: [[13, 10], [17, 10], [17, 13.5], [13, 13.5]]}
  - {name: M5, kind: machine, polygon: [[23, 10], [27, 10], [27, 13.5], [23, 13.5]]}
  - {name: M6, kind: machine, polygon: [[33, 10], [37, 10], [37, 13.5], [33, 13.5]]}
  - {name: conveyor-in, kind: fixture, polygon: [[0, 19], [1.5, 19], [1.5, 24], [0, 24]]}
  - {name: conveyor-out, kind: fixture, polygon: [[6, 35.5], [12.5, 35.5], [12.5, 37], [6, 37]]}
  - {name: column-c1, kind: pillar, circle: {center: [20, 18.5], radius: 0.3}}
  - {name: column-c2, kind: pillar, circle: {center: [30, 18.5], radius: 0.3}}
  - {name: column-c3, kind: pillar, circle: {center: [42, 18.5], radius: 0.3}}
  - {name: column-s1, kind: pillar, circle: {center: [20, 5], radius: 0.3}}
  - {name: column-s2, kind: pillar, circle: {center: [30, 5], radius: 0.3}}
  - {name: column-n1, kind: pillar, circle: {center: [20, 32], radius: 0.3}}
  - {name: column-n2, kind: pillar, circle: {center: [30, 32], radius: 0.3}}
# Speed zones: an AGV keeps to a zone's limit while any part of its footprint is inside.
# 1.0 m/s in the dock box of the two conveyor stations, where operators load raw parts and take
# finished ones beside the AGV (the conveyor's width, 1.7 m deep: the docked footprint and
# 0.085 m, so that a route passing a docked AGV at the clearance stays out of the box); 1.5 m/s
# on the pedestrian walkway across the cell between the machines and the parking area.
zones:
  - {name: conveyor-in-dock, max_speed_mps: 1.0, polygon: [[1.5, 19], [3.2, 19], [3.2, 24], [1.5, 24]]}
  - {name: conveyor-out-dock, max_speed_mps: 1.0, polygon: [[6, 33.8], [12.5, 33.8], [12.5, 35.5], [6, 35.5]]}
  - {name: walkway, max_speed_mps: 1.5, polygon: [[43, 0], [45, 0], [45, 37], [43, 37]]}
stations:
  # Row A (north): inputs on the central aisle, outputs on the north aisle, heading west.
  - {name: M1-in, kind: machine-input, machine: M1, pose: [15.275, 22.5, 3.14159]}
  - {name: M1-out, kind: machine-output, machine: M1, pose: [15.275, 28.0, 3.14159]}
  - {name: M2-in, kind: machine-input, machine: M2, pose: [25.275, 22.5, 3.14159]}
  - {name: M2-out, kind: machine-output, machine: M2, pose: [25.275, 28.0, 3.14159]}
  - {name: M3-in, kind: machine-input, machine: M3, pose: [35.275, 22.5, 3.14159]}
  - {name: M3-out, kind: machine-output, machine: M3, pose: [35.275, 28.0, 3.14159]}
  # Row B (south): inputs on the central aisle, outputs on the south aisle, heading east.
  - {name: M4-in, kind: machine-input, machine: M4, pose: [14.725, 14.5, 0.0]}
  - {name: M4-out, kind: machine-output, machine: M4, pose: [14.725, 9.0, 0.0]}
  - {name: M5-in, kind: machine-input, machine: M5, pose: [24.725, 14.5, 0.0]}
  - {name: M5-out, kind: machine-output, machine: M5, pose: [24.725, 9.0, 0.0]}
  - {name: M6-in, kind: machine-input, machine: M6, pose: [34.725, 14.5, 0.0]}
  - {name: M6-out, kind: machine-output, machine: M6, pose: [34.725, 9.0, 0.0]}
  # Conveyors at the west end: finished parts leave on the north wall, raw parts enter on the
  # west wall.
  - {name: load, kind: load, machine: conveyor-in, pose: [2.5, 21.5, -1.5708]}
  - {name: unload, kind: unload, machine: conveyor-out, pose: [9.5, 34.5, 3.14159]}
  # Parking and charging bays in the east area, side by side 2 m apart: the north row heads
  # south, the south row heads north.
  - {name: park-1, kind: parking, pose: [50.0, 29.0, -1.5708]}
  - {name: park-2, kind: parking, pose: [52.0, 29.0, -1.5708]}
  - {name: park-3, kind: parking, pose: [54.0, 29.0, -1.5708]}
  - {name: park-7, kind: parking, pose: [56.0, 29.0, -1.5708]}
  - {name: park-8, kind: parking, pose: [58.0, 29.0, -1.5708]}
  - {name: park-4, kind: parking, pose: [50.0, 8.0, 1.5708]}
  - {name: park-5, kind: parking, pose: [52.0, 8.0, 1.5708]}
  - {name: park-6, kind: parking, pose: [54.0, 8.0, 1.5708]}
  - {name: charge-1, kind: charging, pose: [56.0, 8.0, 1.5708]}
  - {name: charge-2, kind: charging, pose: [58.0, 8.0, 1.5708]}
