"""``python -m mol_drum.validate``: the validation suite (see
:mod:`mol_drum.verification.validate`)."""

import sys

from .verification.validate import main

if __name__ == "__main__":
    sys.exit(main())
