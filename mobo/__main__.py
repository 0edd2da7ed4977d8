"""``python -m mobo`` runs the command line."""

import sys

from mobo.cli import main

sys.exit(main())
