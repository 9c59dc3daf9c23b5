# Layout comparison: the default cell (layouts/fmc-cell.yaml, conveyor on the west wall) against
# variant B (layouts/fmc-cell-b.yaml, conveyors on the east wall), same parts, 4 AGVs.
# Layout paths are relative to the base scenario (experiments/default.yaml).
#   fleet study experiments/layouts.yaml && fleet compare results/layouts
# Small on purpose: 2 layouts x 6 replications of 4 simulated hours run in well under a minute on
# 2 cores with a warm route cache; variant B's 200 routes are planned once (several minutes cold).
study:
  name: layouts
  scenario: default.yaml
  set:
    fleet.agvs.rbk: 4
  sweep:
    layout: [../layouts/fmc-cell.yaml, ../layouts/fmc-cell-b.yaml]
  replications: 6
  seed: 2026
  warmup_s: 1800
  horizon_s: 14400
