"""Public names of a package, imported on first use (PEP 562).

Every layer's ``__init__`` lists its public names and the module that defines each; nothing
is imported until a name is used, so ``import mol_drum.model`` stays instant and a package's
front page can name modules that import each other without a cycle.

:func:`moved_module` keeps a renamed module's former dotted name importable for one release
(``from mol_drum.inverse.fit import X`` after ``fit.py`` became ``fitting.py``), with a
``DeprecationWarning``.
"""

from __future__ import annotations

import importlib
import sys
import types
import warnings

__all__ = ["lazy_exports", "moved_module"]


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


def moved_module(old: str, new: str) -> types.ModuleType:
    """Register ``old``, the former dotted name of the module ``new``, as its deprecated
    alias in ``sys.modules``: ``from old import X`` gives ``new.X`` with a
    ``DeprecationWarning``.

    Only the import system sees the alias: the package's attribute of that name (a function
    that once shadowed its module, e.g. ``mol_drum.inverse.fit``) is left as it is, and no
    file ``old`` exists, so nothing lists the alias as a module of its own.

    Parameters
    ----------
    old, new : str
        Absolute dotted module names (``"mol_drum.inverse.fit"``,
        ``"mol_drum.inverse.fitting"``).

    Returns
    -------
    types.ModuleType
        The alias (the one already registered, if any).
    """
    alias = types.ModuleType(old, f"Deprecated alias of :mod:`{new}` (renamed).")

    def __getattr__(name):
        if name.startswith("__") and name != "__all__":    # probes such as __file__: quiet
            raise AttributeError(f"module {old!r} has no attribute {name!r}")
        warnings.warn(f"the module {old} is now {new}: import {name} from there (the old "
                      "path goes in the next release)", DeprecationWarning, stacklevel=2)
        return getattr(importlib.import_module(new), name)

    def __dir__():
        return dir(importlib.import_module(new))

    alias.__getattr__, alias.__dir__ = __getattr__, __dir__
    return sys.modules.setdefault(old, alias)
