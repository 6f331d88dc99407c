"""robodiag first-party plugin: fpde."""
