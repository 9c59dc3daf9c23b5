# Fleet-size study of the default cell (experiments/default.yaml): throughput and request waiting
# time against the number of AGVs, 5 replications each with common random numbers (replication r
# sees the same part releases and processing times in every configuration).
#   fleet study experiments/fleet-size.yaml            # local worker processes
#   fleet study experiments/fleet-size.yaml --dask local
#   fleet compare results/fleet-size                   # intervals, pairs, fleet-size curve
# Small on purpose: 4 configurations x 5 replications of 4 simulated hours (30 min warm-up) run in
# well under a minute on 2 cores once the route cache is warm (planning the cell's 200 routes
# cold takes several minutes, once). Raise horizon_s and replications for tighter intervals.
study:
  name: fleet-size
  scenario: default.yaml
  sweep:
    fleet.agvs.rbk: [2, 3, 4, 6]
  replications: 5
  seed: 2026
  warmup_s: 1800
  horizon_s: 14400
