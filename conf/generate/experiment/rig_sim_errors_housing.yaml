# @package _global_
# rig_sim_errors read through a force-driven housing mode (gearml.signals.transfer.ForcePath)
# instead of rig_10khz's base-excited gear-body modes (issue #14): an accelerometer on a
# casing reads the casing's response to the forces the shaft puts into it. The SpectraQuest
# casing's modes are not documented, and its four accelerometers read 32x lines of 0.05-0.31
# of their RMS (they sit at four places on it), so the housing mode is drawn per recording:
# natural frequency uniform in 400-4000 Hz (ASSUMED: where a small cast casing's first wall
# and bearing-cap modes lie), damping ratio 0.02-0.1 (bolted casing to a damped mount),
# modal mass 5 kg (the seed_rig preset; it sets the level, which SpectraQuest's undocumented
# units cannot check). After it, one accelerometer-mount mode at 7-10 kHz with unit gain
# (as sensor=seed_rig). See README, "Does a simulated healthy gear look like a real one?".
defaults:
  - rig_sim_errors
name: rig_sim_errors_housing
sensor:
  path:
    preset: seed_rig
    natural_frequency_range_hz: [400.0, 4000.0]
    damping_range: [0.02, 0.1]
  housing:
    n_modes: 1
    resonance_range_hz: [7000.0, 10000.0]
    damping_range: [0.02, 0.05]
    gain_range: [1.0, 1.0]
  shaft:
    # the housing path reads the mesh about 2.2x lower than rig_10khz's gear-body path
    # (geometric mean over 12 healthy rig_sim_errors recordings, noiseless, same draws), so
    # the shaft lines' mount mass (CALIBRATED, as in rig_sim_errors) is 2.2x larger
    mount_mass_kg_range: [1.5, 4.4]
