# gearml.physics.dynamics.dynamic_preset; mesh damping follows the healthy mean stiffness.
preset: physical
method: rk4            # compiled explicit RK4 (default step 6.25 us)
step_s: null
