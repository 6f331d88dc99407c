"""robodiag first-party plugin: spc."""
