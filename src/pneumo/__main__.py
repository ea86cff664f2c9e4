"""``python -m pneumo`` runs the command line."""

import sys

from pneumo.cli import main

sys.exit(main())
