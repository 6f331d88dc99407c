"""robodiag fleet plugin: a unit over time (``+stage=history``) and the fleet view
(``+stage=fleet``), read from the tracking store."""
