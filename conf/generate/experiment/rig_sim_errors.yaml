# @package _global_
# rig_sim with ISO 1328 gear deviations (classes 5-8 on both gears, drawn per recording)
# and one-sided tooth contact (issue #14).
defaults:
  - rig_sim
  - override /errors: iso1328
name: rig_sim_errors
# Shaft-locked forces the dynamics lack (gearml.signals.sensor.ShaftExcitation): residual
# unbalance of the three shafts at 1x each, F = m e Omega^2 with e = G / Omega_service
# (ISO 21940-11; G drawn in [1, 6.3] mm/s, G 6.3 being the grade for gears and general
# machinery; a balanced rotor sits anywhere below its limit), and misalignment of the
# motor coupling on the input shaft at harmonics 1-5 of it; both through the accelerance
# of the gearbox on its mount (SDOF, 3-6 Hz, zeta 0.05-0.1: a mass line 1/m at the shaft
# orders). Rotor masses: input 1.0 kg (32-tooth pinion 0.15 kg, geometry disc estimate,
# + 3/4 in steel shaft ~0.3 m 0.67 kg + coupling hub ~0.15 kg), intermediate 2.15 kg
# (80-tooth wheel 1.10 kg + 48-tooth pinion ~0.38 kg + shaft 0.67 kg), output 1.5 kg
# (64-tooth wheel ~0.69 kg + shaft + brake hub): ASSUMPTIONS (the maker's drawings were not
# available). CALIBRATED, not physical: the mount mass (0.7-2 kg, where the housing of such
# a rig weighs 10-20 kg: it absorbs the default sensor chain's absolute level, which is
# about 10x too high, see README "Levels against the real rigs") and the misalignment forces
# per harmonic, set from the healthy real spectra's shaft lines (channel medians, dB re
# RMS: 1x -44, 2x -37, 3x -18, 4x -38, 5x -34). The real 3x dominance is what a misaligned
# three-jaw (spider) coupling gives; the rig's coupling type is not documented here.
sensor:
  shaft:
    service_speed_rpm: 1800.0
    balance_grade_mm_s_range: [1.0, 6.3]
    rotor_orders: [1.0, 0.4, 0.3]
    rotor_masses_kg: [1.0, 2.15, 1.5]
    misalignment_order: 1.0
    misalignment_force_n_ranges: [[0.2, 0.8], [1.0, 3.5], [8.0, 35.0], [1.0, 3.5], [1.2, 5.0]]
    mount_mass_kg_range: [0.7, 2.0]
    mount_frequency_hz_range: [3.0, 6.0]
    mount_damping_range: [0.05, 0.1]
