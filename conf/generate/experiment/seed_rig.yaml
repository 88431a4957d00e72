# @package _global_
# The seed's rig (seed paper Sec. 5): the accelerometer on the pinion bearing housing read
# through the force path of gearml.signals.transfer (sensor=seed_rig: one 600 Hz housing
# mode), and the corner contact that the loaded tooth deflection closes at engagement
# (dynamics.contact_extension=loaded: gearml.physics.stiffness.mesh_stiffness builds each
# recording's TVMS at its own torque; issue #14). Grades, speeds and torques as the demo.
# Compare the levels: python benchmarks/levels_vs_rigs.py
defaults:
  - override /sensor: seed_rig
name: seed_rig
dynamics:
  contact_extension: loaded      # none (default, absent: steps at engagement) | loaded
