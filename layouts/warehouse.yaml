# A narrow-aisle warehouse section of 43 m x 27 m: seven rack rows (single-deep against the west
# wall and at the east end, double-deep between) 13 m long, six aisles of 3.0 m and 2.8 m, cross
# aisles of 7 m at both ends, a dock on the east wall and a charger on the north wall.
#
# A car-like AGV (2.9 m turning radius) cannot turn around inside an aisle: aisles alternate
# direction (A1, A3, A5 northbound; A2, A4, A6 southbound), the storage stations sit mid-aisle
# heading along it, and every route enters and leaves aisles through the cross aisles. Neighbouring
# aisles are 5.4 m apart, less than a U-turn's 5.8 m, so routes between them go around a rack row.
# The dock lane east of the last rack is 9.3 m wide: dock-in and dock-out are drive-through
# stations in two lanes side by side, both southbound (entered from the north cross aisle, left
# to the south one), so an AGV docked at one never stands in the way to the other.
name: warehouse
description: Narrow-aisle warehouse section (aisles 2.8-3.0 m) with a dock and a charger
bounds: [0, 0, 43, 27]
clearance_m: 0.1
# The storage stations are pick positions in the middle of one-way aisles: an AGV docked there
# blocks its aisle, and the AGV behind it waits (traffic management) rather than going round the
# whole section; so routes here may pass other stations' docked poses.
station_keep_out: {enabled: false}
obstacles:
  - {name: rack-1, kind: rack, polygon: [[0, 7], [1.2, 7], [1.2, 20], [0, 20]]}
  - {name: rack-2, kind: rack, polygon: [[4.2, 7], [6.6, 7], [6.6, 20], [4.2, 20]]}
  - {name: rack-3, kind: rack, polygon: [[9.6, 7], [12.0, 7], [12.0, 20], [9.6, 20]]}
  - {name: rack-4, kind: rack, polygon: [[14.8, 7], [17.2, 7], [17.2, 20], [14.8, 20]]}
  - {name: rack-5, kind: rack, polygon: [[20.2, 7], [22.6, 7], [22.6, 20], [20.2, 20]]}
  - {name: rack-6, kind: rack, polygon: [[25.6, 7], [28.0, 7], [28.0, 20], [25.6, 20]]}
  - {name: rack-7, kind: rack, polygon: [[31.0, 7], [32.2, 7], [32.2, 20], [31.0, 20]]}
  - {name: dock, kind: fixture, polygon: [[41.5, 7], [43, 7], [43, 20], [41.5, 20]]}
# Speed zones: an AGV keeps to a zone's limit while any part of its footprint is inside.
# 1.5 m/s in the rack block (its narrow aisles, 2.8-3.0 m, are where the pickers walk: an AGV
# entering one has slowed before its front crosses the rack ends); 1.0 m/s in the dock lane,
# where operators load and unload beside the docked AGVs. The cross aisles (7 m) keep the
# vehicle's own limits.
zones:
  - {name: rack-aisles, max_speed_mps: 1.5, polygon: [[0, 7], [32.2, 7], [32.2, 20], [0, 20]]}
  - {name: dock-lane, max_speed_mps: 1.0, polygon: [[32.2, 7], [41.5, 7], [41.5, 20], [32.2, 20]]}
stations:
  - {name: A1-13, kind: storage, pose: [2.7, 13.5, 1.5708]}
  - {name: A2-13, kind: storage, pose: [8.1, 13.5, -1.5708]}
  - {name: A3-13, kind: storage, pose: [13.4, 13.5, 1.5708]}
  - {name: A4-13, kind: storage, pose: [18.7, 13.5, -1.5708]}
  - {name: A5-13, kind: storage, pose: [24.1, 13.5, 1.5708]}
  - {name: A6-13, kind: storage, pose: [29.5, 13.5, -1.5708]}
  - {name: dock-in, kind: unload, machine: dock, pose: [40.6, 10.5, -1.5708]}
  - {name: dock-out, kind: load, machine: dock, pose: [37.4, 13.5, -1.5708]}
  - {name: charger, kind: charging, pose: [20.0, 26.0, 3.14159]}
