# Traffic study of the default cell (experiments/default.yaml): what congestion costs as the fleet
# grows. Every fleet size runs with traffic management (space-time reservations, AGVs wait for a
# conflict-free departure, at their start or at a holding point on the way) and without it (AGVs
# drive through each other), with common random numbers: replication r sees the same part
# releases and processing times in all ten configurations, so each run with traffic has a twin
# without it on the same seed.
#   fleet study experiments/traffic.yaml
#   fleet compare results/traffic          # intervals, pairs, the traffic factor per fleet size
# The study dashboard (results/traffic/dashboard.html) draws the traffic factor (throughput with
# traffic over without, paired-seed 95% interval) against the fleet size. Small on purpose:
# 10 configurations x 3 replications of 3 simulated hours. No warm-up: the twins start alike, and
# a warm-up cut would count an exit that traffic moved across it with traffic and not without
# (docs/model.md). Raise horizon_s and replications for tighter intervals.
study:
  name: traffic
  scenario: default.yaml
  sweep:
    fleet.agvs.rbk: [2, 4, 6, 8, 10]
    traffic.enabled: [true, false]
  replications: 3
  seed: 2026
  warmup_s: 0
  horizon_s: 10800
