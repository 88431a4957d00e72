# gearml.physics.dynamics.dynamic_preset; mesh damping follows the healthy mean stiffness.
preset: physical
method: rk4            # compiled explicit RK4 (default step 6.25 us)
step_s: null
# Optional per-recording nuisance (absent = off; not written here as null, since a new key
# would change every existing dataset's config hash): log-uniform factors on the preset,
# e.g. +dynamics.bearing_stiffness_scale_range=[0.3,3.0] +dynamics.gear_mass_scale_range=[0.4,2.5]
# (bearing stiffness; gear masses and inertias -- they move the modes a tooth fault rings).
# Optional contact_extension (absent = none, so existing hashes stay): loaded = the corner
# contact that the loaded deflection closes (gearml.physics.stiffness.mesh_stiffness; linear
# model only, not with gear errors), e.g. experiment=seed_rig or +dynamics.contact_extension=loaded.
