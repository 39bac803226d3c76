"""Stage 1: tool-path allocation by a jitted NSGA-II over the two-part chromosome."""
