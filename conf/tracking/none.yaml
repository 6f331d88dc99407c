# No tracking: nothing is logged and no result is reused.
backend: none
