"""``mol_drum.plot``: the paper's figures of a run, :mod:`mol_drum.io.plot` under a short name.

>>> from mol_drum.plot import diagram          # doctest: +SKIP
>>> diagram(result).savefig("diagram.png")     # doctest: +SKIP
"""

from .io.plot import *  # noqa: F403 -- the short name of the io layer's figure module
from .io.plot import __all__  # noqa: F401
