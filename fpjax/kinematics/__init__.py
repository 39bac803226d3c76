"""Forward kinematics of the AIRs in JAX: serial chains, the built-in 6-DoF AIR, sphere models."""
