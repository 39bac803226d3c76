"""Forward kinematics of the AIRs in JAX: serial chains, the built-in 6-DoF AIR, sphere models.

Importing it turns on 64-bit floats in JAX: Stage 2 places the roller within 0.1 mm, and the plan's
validator recomputes every constraint in float64.
"""

import jax

jax.config.update("jax_enable_x64", True)
