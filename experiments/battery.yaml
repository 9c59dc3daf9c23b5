# Batteries on the default cell: does a fleet of 6 or 8 AGVs keep up when it has to charge, and
# does a faster charger help? Each trip drains its planned, payload-aware traction energy, plus a
# base load; an AGV below 30% after a job charges to 90% at charge-1 or charge-2.
#   fleet study experiments/battery.yaml && fleet compare results/battery --kpi throughput_per_h
# The battery (2 kWh, 0.15 kW base load) is an assumption for an AGV of this size, not a datum.
# 4 configurations x 3 replications of 8 simulated hours; the charging trips add 34 routes to the
# default cell's 200 (planned once, then cached).
study:
  name: battery
  scenario: default.yaml
  set:
    fleet.battery:
      capacity_kwh: 2.0
      initial_soc: 1.0
      charge_below_soc: 0.3
      charge_to_soc: 0.9
      charge_power_kw: 2.0
      base_power_kw: 0.15
      charging_stations: [charge-1, charge-2]
  sweep:
    fleet.agvs.rbk: [6, 8]
    fleet.battery.charge_power_kw: [2.0, 4.0]
  replications: 3
  seed: 2026
  warmup_s: 1800
  horizon_s: 28800
