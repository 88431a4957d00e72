# @package _global_
# The embedded demo of monitoring (issue #15): 40 gearboxes watched over their life. Each
# unit draws its nuisance once (housing modes and gain, speed-wobble level, the pitted tooth
# and its pit sizes); its life is 3 baseline + 2 more healthy states, then one state in each
# pitting grade, one tooth's pits growing. Every state is recorded at 300 and 500 rpm, 8 N m,
# 4 s at 10 kHz, 30 dB: 40 x 9 x 2 = 720 recordings. Perfect gears (errors: none): with ISO
# 1328 deviations the teeth separate for a fraction of a per cent of the time and the impacts
# differ from run to run, which buries the pits (experiment=demo_units_errors, README).
name: demo_units
design: units
replicates: 1
units:
  n_units: 40
  baseline_states: 3
  healthy_states: 2
  states_per_grade: 1
  pit_growth: 1.25       # largest factor an existing pit's radius grows by from one state to the next
  pit_nucleus: lpstc_pitch   # pits start between the pinion's inner point of single contact and its pitch line (flank: anywhere)
operating:
  speeds_rpm: [300.0, 500.0]
  torques_nm: [8.0]
  speed_fluctuation_rel: [0.0, 0.0002]   # a speed-controlled test rig: up to 0.02 % RMS wobble
sensor:
  duration_s: 4.0
  snr_db: [30.0]
