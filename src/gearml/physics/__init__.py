"""Physics: gear geometry, potential-energy mesh stiffness, 6-DOF dynamics."""
