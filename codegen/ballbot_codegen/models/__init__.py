"""One module per model: bodies, constraints and forces."""
