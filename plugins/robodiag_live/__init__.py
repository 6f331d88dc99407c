"""robodiag_live: live sources, transports and the resident monitoring session."""
