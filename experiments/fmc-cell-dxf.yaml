# The default experiment (experiments/default.yaml; keep the two in step) on the layout imported
# from the cell's DXF floor plan (layouts/dxf/fmc-cell.dxf, see docs/import.md):
#   fleet layout import layouts/dxf/fmc-cell.dxf --map layouts/dxf/fmc-cell.map.yaml --out layouts/fmc-cell-dxf.yaml
#   fleet run experiments/fmc-cell-dxf.yaml
# The import gives the cell's geometry exactly but no speed zones (the drawing holds none), so its
# routes come from the cache entries of experiments/no-zones.yaml.
name: fmc-cell-dxf
layout: ../layouts/fmc-cell-dxf.yaml
fleet:
  agvs: {rbk: 6}
  home_stations: [park-1, park-2, park-3, park-4, charge-1, charge-2, park-5, park-6, park-7, park-8]
  parking_stations: [park-1, park-2, park-3, park-4, charge-1, charge-2, park-5, park-6, park-7,
                     park-8]
  load_time_s: 15
  unload_time_s: 15
  idle_delay_s: 60
machines:
  M1: {input_station: M1-in, output_station: M1-out, input_buffer: 2, output_buffer: 2}
  M2: {input_station: M2-in, output_station: M2-out, input_buffer: 3, output_buffer: 2}
  M3: {input_station: M3-in, output_station: M3-out, input_buffer: 2, output_buffer: 2}
  M4: {input_station: M4-in, output_station: M4-out, input_buffer: 2, output_buffer: 2}
  M5: {input_station: M5-in, output_station: M5-out, input_buffer: 3, output_buffer: 2}
  M6: {input_station: M6-in, output_station: M6-out, input_buffer: 2, output_buffer: 2}
part_types:
  housing:
    mass_kg: 120
    source: load
    sink: unload
    release: {kind: poisson, rate_per_h: 22}
    routing:
      - {station: M1, time: {dist: triangular, low_s: 100, mode_s: 120, high_s: 150}}
      - {station: M2, time: {dist: normal, mean_s: 60, std_s: 10}}
      - {station: M6, time: {dist: uniform, low_s: 90, high_s: 130}}
  shaft:
    mass_kg: 60
    source: load
    sink: unload
    release: {kind: poisson, rate_per_h: 22}
    routing:
      - {station: M4, time: {dist: lognormal, mean_s: 110, std_s: 25}}
      - {station: M5, time: {dist: constant, value_s: 55}}
      - {station: M3, time: {dist: exponential, mean_s: 100}}
  bracket:
    mass_kg: 250
    source: load
    sink: unload
    release: {kind: interval, interval_s: 225}
    routing:
      - {station: M2, time: {dist: triangular, low_s: 60, mode_s: 75, high_s: 100}}
      - {station: M5, time: {dist: uniform, low_s: 50, high_s: 80}}
dispatching: nearest_vehicle
horizon_s: 86400
warmup_s: 7200
seed: 1
traffic: {enabled: true}
travel_model: dynamic
constant_speed: {speed_mps: 1.5, acceleration_mps2: 0.5}
