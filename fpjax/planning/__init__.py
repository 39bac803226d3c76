"""Stage 2: coordinated multi-AIR path planning (augmented-Lagrangian IK, base placement)."""
