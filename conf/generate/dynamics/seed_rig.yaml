# The seed rig's drive line (gearml.physics.dynamics preset seed_rig): the physical set on
# the plain ("friction") bearings the seed's rig runs on (seed Sec. 5): 6.56e7 N/m (its
# Table 1), damping 0.3 of critical (an oil film; ASSUMPTION).
preset: seed_rig
method: rk4            # compiled explicit RK4 (default step 6.25 us)
step_s: null
