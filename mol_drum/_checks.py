"""The checks of a value given by a user (the lowest layer: imports nothing of mol_drum).

Every parameter class, :func:`mol_drum.solve`, every integrator option and the public
functions of ``analysis``, ``batch`` and ``inverse`` go through these, so the same value is
accepted or refused everywhere:

- :func:`require_number`: real numbers (Python or numpy) are accepted, bools and strings
  never (``True`` is not 1 h, ``"5"`` is not 5 mm);
- :func:`require_choice`: one of a fixed set of names (``"must be one of"`` lives here only);
- :func:`require_flag`: ``True`` or ``False`` (or a numpy bool), never ``"no"`` (truthy) or 1;
- :func:`require_interval`: two numbers ``(low, high)`` with low < high (or two different
  numbers in either order), each inside optional bounds.

Each refusal is a ``ValueError`` that names the parameter and what is allowed.
"""

from __future__ import annotations

import math
import numbers

import numpy as np

__all__ = ["require_number", "require_choice", "require_flag", "require_interval"]


def require_number(name: str, value, lo=None, hi=None, *, integer: bool = False,
                   lo_open: bool = False, hi_open: bool = False, unit: str = ""):
    """``value`` as a float (or an int with ``integer``), or ValueError naming ``name``.

    Parameters
    ----------
    name : str
        The parameter, as the user spells it (it starts every message).
    value
        A real number: int, float or a numpy scalar. bool, str, None, sequences, complex and
        non-finite values are refused.
    lo, hi : float, optional
        Bounds; inclusive unless ``lo_open``/``hi_open``.
    integer : bool
        Require an integer (int or numpy integer; an integral float such as 3.0 is refused).
    unit : str
        Unit for the messages, e.g. "mm" or "h".

    Returns
    -------
    float or int

    Raises
    ------
    ValueError
        "``name`` must be ..., got ..." (wrong type) or "``name`` = v is out of range:
        need ..." (outside the bounds).
    """
    suffix = f" {unit}" if unit else ""
    kind = "an integer" if integer else "a number"
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Real) or (
            integer and not isinstance(value, numbers.Integral)):
        raise ValueError(f"{name} must be {kind}{f' ({unit})' if unit else ''}, "
                         f"got {value!r} ({type(value).__name__})")
    number = int(value) if integer else float(value)
    if not math.isfinite(number):
        raise ValueError(f"{name} = {value!r} is out of range: need a finite number"
                         f"{f' ({unit})' if unit else ''}")
    below = lo is not None and (number <= lo if lo_open else number < lo)
    above = hi is not None and (number >= hi if hi_open else number > hi)
    if below or above:
        raise ValueError(f"{name} = {value!r} is out of range: need "
                         f"{_range(name, lo, hi, lo_open, hi_open, integer)}{suffix}")
    return number


def _range(name, lo, hi, lo_open, hi_open, integer):
    what = f"an integer {name}" if integer else name
    if lo is not None and hi is not None:
        return f"{lo:g} {'<' if lo_open else '<='} {name} {'<' if hi_open else '<='} {hi:g}" \
            + (" (an integer)" if integer else "")
    if lo is not None:
        return f"{what} {'>' if lo_open else '>='} {lo:g}"
    return f"{what} {'<' if hi_open else '<='} {hi:g}"


def require_choice(name: str, value, choices, *, also: str = ""):
    """``value`` if it is one of ``choices``, else ValueError naming ``name`` and the choices.

    Parameters
    ----------
    name : str
        The parameter, as the user spells it.
    value
        Compared by equality and type: ``True`` is not the choice ``1``, ``1.0`` not ``"1"``.
    choices : iterable
        The allowed values (a dict's keys, a tuple of names, ...).
    also : str, optional
        What else the caller accepts, for the message (e.g. ``"a callable"``); the caller
        checks that case itself before calling.

    Returns
    -------
    The value, unchanged.
    """
    allowed = list(choices)
    for choice in allowed:
        if type(choice) is type(value) and choice == value:
            return value
    shown = ", ".join(repr(c) for c in allowed) + (f" or {also}" if also else "")
    raise ValueError(f"{name} must be one of {shown}; got {value!r}")


def require_flag(name: str, value) -> bool:
    """``value`` as a bool if it is ``True``/``False`` (or a numpy bool), else ValueError.

    ``"no"``, ``1``, ``None`` and other truthy or falsy stand-ins are refused: a flag given as
    the string ``"no"`` would otherwise switch the option on.
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise ValueError(f"{name} must be True or False, got {value!r} ({type(value).__name__})")


def require_interval(name: str, pair, lo=None, hi=None, *, either_order: bool = False,
                     unit: str = "") -> tuple[float, float]:
    """``pair`` as two floats ``(a, b)`` with a < b, or ValueError naming ``name``.

    Parameters
    ----------
    name : str
        The parameter, as the user spells it; its items are named ``name[0]``, ``name[1]``.
    pair
        A sequence of two real numbers (each checked by :func:`require_number`).
    lo, hi : float, optional
        Inclusive bounds of both numbers.
    either_order : bool
        Accept b < a too (two different numbers, e.g. the radii of an image's top and bottom
        edges, which may be given either way up).
    unit : str
        Unit for the messages.

    Returns
    -------
    tuple of float
        ``(a, b)`` in the order given.
    """
    suffix = f" ({unit})" if unit else ""
    if isinstance(pair, (str, bytes)) or not hasattr(pair, "__len__") or len(pair) != 2:
        raise ValueError(f"{name} must be two numbers ({name}[0], {name}[1]){suffix}, "
                         f"got {pair!r}")
    a, b = (require_number(f"{name}[{k}]", v, lo, hi, unit=unit) for k, v in enumerate(pair))
    if a == b or (b < a and not either_order):
        need = f"{name}[0] != {name}[1]" if either_order else f"{name}[0] < {name}[1]"
        raise ValueError(f"{name} = {tuple(pair)!r} is out of range: need {need}{suffix}")
    return a, b
