"""The numba simulator: physics, referee, skills and behaviours over batches of fields."""
