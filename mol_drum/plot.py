"""``mol_drum.plot``: the paper's figures of a run, :mod:`mol_drum.io.plot` under a short name,
and :func:`~mol_drum.io.data_model.data_model` (a record in phi against its model).

>>> from mol_drum.plot import diagram          # doctest: +SKIP
>>> diagram(result).savefig("diagram.png")     # doctest: +SKIP
"""

from .io.data_model import data_model
from .io.plot import *  # noqa: F403 -- the short name of the io layer's figure module
from .io.plot import __all__ as _plot_all

__all__ = [*_plot_all, "data_model"]
