"""robodiag first-party plugin: health."""
