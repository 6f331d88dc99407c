"""`python -m robodiag +robot=... +stage=...`"""

from robodiag.cli import entry

entry()
