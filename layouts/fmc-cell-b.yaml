# Variant B of layouts/fmc-cell.yaml (keep the two in step): the same machines, columns and bays
# with the conveyors at the other end. The machine block is the same, 10 m further east; the
# parking and charging bays are those of the cell, mirrored to the west (a 12 m area west of a
# west end of 11 m); load and unload sit on conveyors on the east wall (an east end of 13 m),
# both heading north, unload 9 m before load. Parts enter and leave next to M3/M6 rather than
# M1/M4, so the first legs get longer and the last legs shorter; experiments/layouts.yaml
# compares the two. Station names are those of fmc-cell, so every scenario of the cell runs on
# either layout. Routes keep clear of the other stations (station_keep_out, the default), as in
# the cell.
name: fmc-cell-b
description: Variant B of fmc-cell, the load/unload conveyors at the east end
bounds: [0, 0, 60, 37]
clearance_m: 0.1
obstacles:
  - {name: M1, kind: machine, polygon: [[23, 23.5], [27, 23.5], [27, 27], [23, 27]]}
  - {name: M2, kind: machine, polygon: [[33, 23.5], [37, 23.5], [37, 27], [33, 27]]}
  - {name: M3, kind: machine, polygon: [[43, 23.5], [47, 23.5], [47, 27], [43, 27]]}
  - {name: M4, kind: machine, polygon: [[23, 10], [27, 10], [27, 13.5], [23, 13.5]]}
  - {name: M5, kind: machine, polygon: [[33, 10], [37, 10], [37, 13.5], [33, 13.5]]}
  - {name: M6, kind: machine, polygon: [[43, 10], [47, 10], [47, 13.5], [43, 13.5]]}
  - {name: conveyor-in, kind: fixture, polygon: [[58.5, 15], [60, 15], [60, 20], [58.5, 20]]}
  - {name: conveyor-out, kind: fixture, polygon: [[58.5, 6], [60, 6], [60, 11], [58.5, 11]]}
  - {name: column-c1, kind: pillar, circle: {center: [30, 18.5], radius: 0.3}}
  - {name: column-c2, kind: pillar, circle: {center: [40, 18.5], radius: 0.3}}
  - {name: column-c3, kind: pillar, circle: {center: [18, 18.5], radius: 0.3}}
  - {name: column-s1, kind: pillar, circle: {center: [30, 5], radius: 0.3}}
  - {name: column-s2, kind: pillar, circle: {center: [40, 5], radius: 0.3}}
  - {name: column-n1, kind: pillar, circle: {center: [30, 32], radius: 0.3}}
  - {name: column-n2, kind: pillar, circle: {center: [40, 32], radius: 0.3}}
# Speed zones (an AGV keeps to a zone's limit while any part of its footprint is inside):
# 1.0 m/s in the dock box of every machine station and of the two conveyor stations, where an
# operator loads and unloads beside the AGV: at a machine, the docked footprint and 0.085 m on
# every side, out to the machine face (a route passing a docked AGV at the clearance stays out
# of the box); at a conveyor, its width and 1.7 m deep;
# 1.5 m/s on the pedestrian walkway across the cell between the machines and the parking area.
zones:
  - {name: M1-in-dock, max_speed_mps: 1.0, polygon: [[23.585, 21.8], [26.415, 21.8], [26.415, 23.5], [23.585, 23.5]]}
  - {name: M1-out-dock, max_speed_mps: 1.0, polygon: [[23.585, 27], [26.415, 27], [26.415, 28.7], [23.585, 28.7]]}
  - {name: M2-in-dock, max_speed_mps: 1.0, polygon: [[33.585, 21.8], [36.415, 21.8], [36.415, 23.5], [33.585, 23.5]]}
  - {name: M2-out-dock, max_speed_mps: 1.0, polygon: [[33.585, 27], [36.415, 27], [36.415, 28.7], [33.585, 28.7]]}
  - {name: M3-in-dock, max_speed_mps: 1.0, polygon: [[43.585, 21.8], [46.415, 21.8], [46.415, 23.5], [43.585, 23.5]]}
  - {name: M3-out-dock, max_speed_mps: 1.0, polygon: [[43.585, 27], [46.415, 27], [46.415, 28.7], [43.585, 28.7]]}
  - {name: M4-in-dock, max_speed_mps: 1.0, polygon: [[23.585, 13.5], [26.415, 13.5], [26.415, 15.2], [23.585, 15.2]]}
  - {name: M4-out-dock, max_speed_mps: 1.0, polygon: [[23.585, 8.3], [26.415, 8.3], [26.415, 10], [23.585, 10]]}
  - {name: M5-in-dock, max_speed_mps: 1.0, polygon: [[33.585, 13.5], [36.415, 13.5], [36.415, 15.2], [33.585, 15.2]]}
  - {name: M5-out-dock, max_speed_mps: 1.0, polygon: [[33.585, 8.3], [36.415, 8.3], [36.415, 10], [33.585, 10]]}
  - {name: M6-in-dock, max_speed_mps: 1.0, polygon: [[43.585, 13.5], [46.415, 13.5], [46.415, 15.2], [43.585, 15.2]]}
  - {name: M6-out-dock, max_speed_mps: 1.0, polygon: [[43.585, 8.3], [46.415, 8.3], [46.415, 10], [43.585, 10]]}
  - {name: conveyor-in-dock, max_speed_mps: 1.0, polygon: [[56.8, 15], [58.5, 15], [58.5, 20], [56.8, 20]]}
  - {name: conveyor-out-dock, max_speed_mps: 1.0, polygon: [[56.8, 6], [58.5, 6], [58.5, 11], [56.8, 11]]}
  - {name: walkway, max_speed_mps: 1.5, polygon: [[15, 0], [17, 0], [17, 37], [15, 37]]}
stations:
  # Row A (north): inputs on the central aisle, outputs on the north aisle, heading west.
  - {name: M1-in, kind: machine-input, machine: M1, pose: [25.275, 22.5, 3.14159]}
  - {name: M1-out, kind: machine-output, machine: M1, pose: [25.275, 28.0, 3.14159]}
  - {name: M2-in, kind: machine-input, machine: M2, pose: [35.275, 22.5, 3.14159]}
  - {name: M2-out, kind: machine-output, machine: M2, pose: [35.275, 28.0, 3.14159]}
  - {name: M3-in, kind: machine-input, machine: M3, pose: [45.275, 22.5, 3.14159]}
  - {name: M3-out, kind: machine-output, machine: M3, pose: [45.275, 28.0, 3.14159]}
  # Row B (south): inputs on the central aisle, outputs on the south aisle, heading east.
  - {name: M4-in, kind: machine-input, machine: M4, pose: [24.725, 14.5, 0.0]}
  - {name: M4-out, kind: machine-output, machine: M4, pose: [24.725, 9.0, 0.0]}
  - {name: M5-in, kind: machine-input, machine: M5, pose: [34.725, 14.5, 0.0]}
  - {name: M5-out, kind: machine-output, machine: M5, pose: [34.725, 9.0, 0.0]}
  - {name: M6-in, kind: machine-input, machine: M6, pose: [44.725, 14.5, 0.0]}
  - {name: M6-out, kind: machine-output, machine: M6, pose: [44.725, 9.0, 0.0]}
  # Conveyors on the east wall, heading north: outputs M5/M6 reach unload straight from the
  # south aisle, load is left into the central or the north aisle.
  - {name: load, kind: load, machine: conveyor-in, pose: [57.5, 17.5, 1.5708]}
  - {name: unload, kind: unload, machine: conveyor-out, pose: [57.5, 8.5, 1.5708]}
  # Parking and charging bays in the west area, side by side 2 m apart: the north row heads
  # south, the south row heads north.
  - {name: park-1, kind: parking, pose: [10.0, 29.0, -1.5708]}
  - {name: park-2, kind: parking, pose: [8.0, 29.0, -1.5708]}
  - {name: park-3, kind: parking, pose: [6.0, 29.0, -1.5708]}
  - {name: park-7, kind: parking, pose: [4.0, 29.0, -1.5708]}
  - {name: park-8, kind: parking, pose: [2.0, 29.0, -1.5708]}
  - {name: park-4, kind: parking, pose: [10.0, 8.0, 1.5708]}
  - {name: park-5, kind: parking, pose: [8.0, 8.0, 1.5708]}
  - {name: park-6, kind: parking, pose: [6.0, 8.0, 1.5708]}
  - {name: charge-1, kind: charging, pose: [4.0, 8.0, 1.5708]}
  - {name: charge-2, kind: charging, pose: [2.0, 8.0, 1.5708]}
