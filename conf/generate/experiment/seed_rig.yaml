# @package _global_
# The seed's rig (seed paper Sec. 5): the accelerometer on the pinion bearing housing read
# through the force path of gearml.signals.transfer (sensor=seed_rig: one 600 Hz housing
# mode), and the corner contact that the loaded tooth deflection closes at engagement
# (dynamics.contact_extension=loaded: gearml.physics.stiffness.mesh_stiffness builds each
# recording's TVMS at its own torque; issue #14). The rig runs on "friction bearings"
# (Sec. 5): dynamics=seed_rig, the physical set on plain bearings (its Table 1 stiffness,
# 6.56e7 N/m; damping 0.3 of critical, an assumption). Housing modal mass 3 kg, the lighter
# end of the seed_rig preset's 10-20 kg casing (5 kg there), on a mount that puts the
# housing's own mode at 570 Hz: k_h = 3 (2 pi 570)^2 N/m. Calibration: coupled with the
# 650 Hz system mode of these bearings, the response then peaks at 586-625 Hz at 100, 300
# and 500 rpm (the seed measures 585-600 Hz); own modes from 555 to 580 Hz do that, while
# at 585-600 Hz the 7th mesh harmonic (665 Hz) wins at 300 rpm (README, *Levels against the
# real rigs*). Grades, speeds and torques as the demo. Compare the levels:
# python benchmarks/levels_vs_rigs.py
defaults:
  - override /sensor: seed_rig
  - override /dynamics: seed_rig
name: seed_rig
dynamics:
  contact_extension: loaded      # none (default, absent: steps at engagement) | loaded
sensor:
  path:
    housing_mass_kg: 3.0
    mount_stiffness_n_per_m: 3.84796e7   # 3 kg x (2 pi 570 Hz)^2
