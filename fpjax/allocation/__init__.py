"""Stage 1: tool-path allocation by a jitted NSGA-II over the two-part chromosome.

Importing it turns on 64-bit floats in JAX: the search runs in float32 (Stage1Config.precision), and
every number fpjax reports is re-evaluated in float64.
"""

import jax

jax.config.update("jax_enable_x64", True)
