"""The figures behind mol_drum's defaults: ``python -m mol_drum.bench defaults`` (see there)."""
import sys

from mol_drum.verification.bench import main

sys.exit(main(["defaults", *sys.argv[1:]]))
