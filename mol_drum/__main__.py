"""``python -m mol_drum``: the command line (see :mod:`mol_drum.io.cli`)."""

import sys

from .io.cli import main

if __name__ == "__main__":
    sys.exit(main())
