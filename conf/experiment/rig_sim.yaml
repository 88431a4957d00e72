# @package _global_
# Rig-matched simulation of the SpectraQuest GDS first stage (32/80) for sim -> real:
# healthy vs a broken tooth on either gear, ~30 Hz input, loads 0-90 % of an ASSUMED
# rated input torque of 10 N m (0 % load is taken as 1 N m of drag: a linear mesh model
# with zero torque does not vibrate). Nuisance: housing resonances, noise, speed wobble
# of the size measured in the recordings (samples/rev 430.2 -> 431.6 from 0 to 60 % load,
# i.e. 0.3 % slip), random start angle.
defaults:
  - override /gear: spectraquest_32_80
  - override /faults: broken_tooth
name: rig_sim
replicates: 4
operating:
  speeds_rpm: [1797.0, 1800.0, 1803.0]
  torques_nm: [1.0, 3.0, 5.0, 7.0, 9.0]
  profiles: [constant]
  speed_fluctuation_rel: [0.0, 0.003]
sensor:
  duration_s: 8.0
  snr_db: [10.0, 20.0]
