"""robodiag first-party plugin: io."""
