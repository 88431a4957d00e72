# @package _global_
# The full-size units design of issue #15 ("data at scale"): 800 gearboxes, each run at two
# duty points of its own (constant speed uniform in 200-600 rpm, torque in 5-15 N m, drawn
# once per unit), watched over 3 baseline + 1 more healthy state and two states in each
# pitting grade (areas uniform in each grade's range, one tooth's pits growing), 2 s at
# 10 kHz; the units cycle through 0 / 10 / 20 / 30 dB. 800 x 12 x 2 = 19,200 recordings, of
# which 14,400 are monitored (not baseline); split by unit 0.15 / 0.15 / 0.70 (train
# experiment=fleet) that is 10,080 monitored training recordings. Perfect gears, wobble as
# the demo (a speed-controlled rig); see README, *Data at scale*.
name: fleet
design: units
replicates: 1
shard_size: 32
units:
  n_units: 800
  baseline_states: 3
  healthy_states: 1
  states_per_grade: 2
  pit_growth: 1.25
  pit_nucleus: lpstc_pitch   # pits start between the pinion's inner point of single contact and its pitch line (flank: anywhere)
  operating_points: 2
  speed_range_rpm: [200.0, 600.0]
  torque_range_nm: [5.0, 15.0]
operating:
  profiles: [constant]
  speeds_rpm: [400.0]     # unused with units.operating_points (kept valid for the grid checks)
  torques_nm: [10.0]
  speed_fluctuation_rel: [0.0, 0.0002]
sensor:
  duration_s: 2.0
  snr_db: [0.0, 10.0, 20.0, 30.0]
