"""`python -m robodiag +robot=... +stage=...`"""

import sys

from robodiag.cli import main

sys.exit(main())
