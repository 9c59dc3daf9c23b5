# A flexible manufacturing cell of 60 m x 37 m: two rows of three machines (M1-M3 north, M4-M6
# south, 4 m x 3.5 m, 6 m apart) with three aisles of 10 m (south, central, north), a west end of
# 13 m with the load and unload conveyors, an east end of 11 m, and a parking and charging area of
# 12 m east of it; building columns in the aisles.
#
# The AGV is car-like: it drives forward only and turns no tighter than 2.9 m (the planner's
# seed paths use arcs of 3.75 m and more), so a U-turn needs an aisle of about 9 m and every
# station must be left driving forward. Docking is drive-by: a machine station lies alongside its
# machine face, 1.0 m from it, heading along the aisle (its x centres the docked footprint on the
# face: the footprint's centre lies 0.275 m ahead of the CG for the RBK robot). Traffic runs
# mostly counter-clockwise: the south aisle eastbound (outputs M4-M6 dock heading east), the east
# end northbound, the north aisle westbound (outputs M1-M3 heading west), the west end
# southbound; the central aisle both ways (inputs M4-M6 heading east, M1-M3 heading west).
#
# Routes keep clear of every station they neither start nor end at (station_keep_out, on by
# default: an AGV docked there is never in another trip's way), so the layout leaves a way past
# every docked AGV: stations in line along an aisle are 10 m apart (room to pull out past the
# next one); unload sits on a conveyor along the north wall at the west end of the north aisle
# (heading west: outputs reach it along the north aisle, and it is left by turning south down the
# west end), load on a conveyor on the west wall 13 m further on (heading south: left by turning
# east into the central aisle); the parking and charging places are drive-through bays side by
# side (2 m apart) in the open east area, one row heading north (entered from the south part of
# the area, left to the north), one row heading south (entered from the north, left to the south),
# with 17 m free between the rows to turn.
name: fmc-cell-holding
description: The fmc-cell with holding points where its traffic meets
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
# Speed zones (an AGV keeps to a zone's limit while any part of its footprint is inside):
# 1.0 m/s in the dock box of every machine station and of the two conveyor stations, where an
# operator loads and unloads beside the AGV: at a machine, the docked footprint and 0.085 m on
# every side, out to the machine face (a route passing a docked AGV at the clearance stays out
# of the box); at a conveyor, its width and 1.7 m deep;
# 1.5 m/s on the pedestrian walkway across the cell between the machines and the parking area.
zones:
  - {name: M1-in-dock, max_speed_mps: 1.0, polygon: [[13.585, 21.8], [16.415, 21.8], [16.415, 23.5], [13.585, 23.5]]}
  - {name: M1-out-dock, max_speed_mps: 1.0, polygon: [[13.585, 27], [16.415, 27], [16.415, 28.7], [13.585, 28.7]]}
  - {name: M2-in-dock, max_speed_mps: 1.0, polygon: [[23.585, 21.8], [26.415, 21.8], [26.415, 23.5], [23.585, 23.5]]}
  - {name: M2-out-dock, max_speed_mps: 1.0, polygon: [[23.585, 27], [26.415, 27], [26.415, 28.7], [23.585, 28.7]]}
  - {name: M3-in-dock, max_speed_mps: 1.0, polygon: [[33.585, 21.8], [36.415, 21.8], [36.415, 23.5], [33.585, 23.5]]}
  - {name: M3-out-dock, max_speed_mps: 1.0, polygon: [[33.585, 27], [36.415, 27], [36.415, 28.7], [33.585, 28.7]]}
  - {name: M4-in-dock, max_speed_mps: 1.0, polygon: [[13.585, 13.5], [16.415, 13.5], [16.415, 15.2], [13.585, 15.2]]}
  - {name: M4-out-dock, max_speed_mps: 1.0, polygon: [[13.585, 8.3], [16.415, 8.3], [16.415, 10], [13.585, 10]]}
  - {name: M5-in-dock, max_speed_mps: 1.0, polygon: [[23.585, 13.5], [26.415, 13.5], [26.415, 15.2], [23.585, 15.2]]}
  - {name: M5-out-dock, max_speed_mps: 1.0, polygon: [[23.585, 8.3], [26.415, 8.3], [26.415, 10], [23.585, 10]]}
  - {name: M6-in-dock, max_speed_mps: 1.0, polygon: [[33.585, 13.5], [36.415, 13.5], [36.415, 15.2], [33.585, 15.2]]}
  - {name: M6-out-dock, max_speed_mps: 1.0, polygon: [[33.585, 8.3], [36.415, 8.3], [36.415, 10], [33.585, 10]]}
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
  # Holding points (kind holding, never kept out of routes): where a trip may stop for traffic,
  # about 6 m before the places where trips of the default experiment met most (the north aisle
  # westbound, the central aisle entered from the west and from the east end). None in the
  # narrow gaps between the machines: an AGV standing there is in the way of the trips that
  # turn into the central aisle.
  - {name: hold-north, kind: holding, pose: [24.0, 30.0, 3.14159]}
  - {name: hold-west, kind: holding, pose: [11.0, 16.0, 0.0]}
  - {name: hold-east, kind: holding, pose: [40.0, 20.0, 3.14159]}
