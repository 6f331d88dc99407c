"""Robot model: one description -> Pinocchio model and MuJoCo model."""
