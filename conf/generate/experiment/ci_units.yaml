# @package _global_
# Tiny units design for tests: 4 gearboxes x (2 baseline + 1 healthy + 1 severe state) at
# 300 rpm, 1 s (5 revolutions, enough for a TSA from the speed channel): 16 recordings.
name: ci_units
design: units
replicates: 1
shard_size: 4
plots: false
units:
  n_units: 4
  baseline_states: 2
  healthy_states: 1
  states_per_grade: 1
  pit_growth: 1.25       # largest factor an existing pit's radius grows by from one state to the next
  pit_nucleus: lpstc_pitch   # pits start between the pinion's inner point of single contact and its pitch line (flank: anywhere)
faults:
  grades:
    - {name: healthy, grade: 0, area_fraction: [0.0, 0.0]}
    - {name: severe, grade: 3, area_fraction: [0.18, 0.26]}
operating:
  speeds_rpm: [300.0]
  torques_nm: [8.0]
sensor:
  duration_s: 1.0
