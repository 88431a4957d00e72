# @package _global_
# rig_sim_errors_housing with a casing of two modes and an uncertain drive line (issue #14).
# (1) Two housing modes summed at the accelerometer (gearml.signals.transfer.ModalForcePath,
#     modal superposition), each drawn in 400-4000 Hz, damping 0.02-0.1; the second's modal
#     mass 0.3-3x the first's (log-uniform). One SDOF casing mode passes either the mesh line
#     (a mode near 32x = 960 Hz) or the separation impacts (a mode near the gear-body modes),
#     never both, where the real accelerometers read a strong 32x line AND high crest factors
#     (README, "Does a simulated healthy gear look like a real one?").
# (2) The drive line's bearing stiffness (x 0.3-3) and gear masses and inertias (x 0.4-2.5)
#     drawn per recording: the SpectraQuest pair's module and face width and its bearings are
#     ASSUMPTIONS (gearml.physics.geometry preset spectraquest_32_80), and the assumed ones put
#     a mesh mode at 1.7 kHz that lifts the 64x harmonic ~20 dB over the 32x line (TVMS: the
#     32x harmonic is 0.24 of the mean stiffness, 64x 0.15).
# Both are uncertainty drawn where the rig's drawings are missing, not a fitted model.
# replicates 16 (960 recordings, 480 healthy; ~5.5 min on 2 cores): the realism check reads
# the 5 and 95 % quantiles; with 120 healthy recordings (replicates 4) the 95 % quantile of the
# 32x line fraction rests on its top 6 (0.186 there, 0.245 with 16 replicates).
defaults:
  - rig_sim_errors_housing
name: rig_sim_errors_casing
replicates: 16
sensor:
  path:
    n_modes: 2
    relative_mass_range: [0.3, 3.0]
dynamics:
  bearing_stiffness_scale_range: [0.3, 3.0]
  gear_mass_scale_range: [0.4, 2.5]
