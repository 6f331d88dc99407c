"""robodiag first-party plugin: sim."""
