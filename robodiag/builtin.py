"""Built-in stages of the core: plugin listing and the run leaderboard."""
