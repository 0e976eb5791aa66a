"""Public names of a package, imported on first use (PEP 562).

Every layer's ``__init__`` lists its public names and the module that defines each; nothing
is imported until a name is used, so ``import mol_drum.model`` stays instant and a package's
front page can name modules that import each other without a cycle.
"""

from __future__ import annotations

import importlib
import sys

__all__ = ["lazy_exports"]


def lazy_exports(package: str, exports: dict):
    """``(__getattr__, __dir__)`` for ``package`` whose names load on first use.

    Parameters
    ----------
    package : str
        The package's ``__name__``.
    exports : dict
        Public name -> relative module that defines it (``".params"``), or
        ``(module, attribute)`` when the name differs from the attribute there (``None``:
        the module itself).
    """
    def __getattr__(name):
        if name not in exports:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        where = exports[name]
        module_name, attribute = where if isinstance(where, tuple) else (where, name)
        module = importlib.import_module(module_name, package)
        value = module if attribute is None else getattr(module, attribute)
        setattr(sys.modules[package], name, value)
        return value

    def __dir__():
        return sorted({*vars(sys.modules[package]), *exports})

    return __getattr__, __dir__
