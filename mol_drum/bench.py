"""``python -m mol_drum.bench``: the benchmark (see :mod:`mol_drum.verification.bench`)."""

import sys

from .verification.bench import main

if __name__ == "__main__":
    sys.exit(main())
