"""Entry point of ``python -m herald_sim``."""

import sys

from herald_sim.cli import main

sys.exit(main())
