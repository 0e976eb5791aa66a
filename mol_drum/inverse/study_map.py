"""The parameter map of a study (:func:`mol_drum.inverse.fit_study`): one vector z of the
study's unknowns -> each record's parameter vector theta_k, and its derivative
G_k = d theta_k / d z for the chain rule J_study = [J_k G_k]_k.

Every free scalar path p of record k is one of

- *shared*: theta_k[p] = z[p] (one value for all records);
- *scaled*, linear: theta_k[p] = z[p] f_k, f_k = ``record.factors[name]`` (z[p] is the
  base, the value at f = 1);
- *scaled*, power: theta_k[p] = z[p] f_k ** z[e], the exponent e (named ``"path^name"``,
  one per declared path) fitted too;
- *scaled* by a callable ``law(base, factors) -> value`` (a :class:`Law`): theta_k[p] =
  law(z[p], factors_k) (its derivative by a central difference);
- *per record*: theta_k[p] = z["name:p"]; so are the record's fitted linear photometric
  coefficients (``"name:photometry.offset[0]"``, ...).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .._checks import require_number
from .parameters import expand

__all__ = ["StudyMap", "build_map", "EXPONENT_RANGE", "parse_law", "Law", "law_entry",
           "resolve_law"]

#: Bounds of a fitted power-law exponent.
EXPONENT_RANGE = (-4.0, 4.0)


@dataclass(frozen=True)
class Law:
    """A callable scaling law ``function(base, factors) -> value`` and what a study folder
    records of it: its qualified name and, if given, a declared ``formula`` (text, for the
    reader: it is never evaluated).

    ``scale={path: fn}`` and ``scale={path: (fn, "base * omega ** 0.5")}`` make one.
    :func:`~mol_drum.inverse.load_study` finds the function again by its qualified name
    when it is importable at module level (:attr:`importable`) and gives the saved values
    at the saved base; otherwise the law is not restored and the study says so.
    """

    function: object
    formula: str | None = None

    def __post_init__(self):
        if not callable(self.function):
            raise ValueError(f"Law function must be callable, got "
                             f"{type(self.function).__name__}")
        if self.formula is not None and not isinstance(self.formula, str):
            raise ValueError(f"Law formula must be text, got {type(self.formula).__name__}")

    def __call__(self, base, factors):
        return self.function(base, factors)

    @property
    def reference(self) -> str:
        """``"module:qualname"`` of the function."""
        f = self.function
        return (f"{getattr(f, '__module__', None) or '?'}:"
                f"{getattr(f, '__qualname__', None) or type(f).__qualname__}")

    @property
    def importable(self) -> bool:
        """Whether :func:`resolve_law` can find the function by :attr:`reference` (defined
        at a module's top level: not a lambda, not local to a function)."""
        return "<" not in self.reference and not self.reference.startswith("?")

    def describe(self) -> str:
        return self.reference + (f" = {self.formula}" if self.formula else "")


def law_entry(law) -> str | list | dict:
    """A declared law as study.json records it: the factor name, [name, "power"], or
    {"callable": "module:qualname", "formula": text or None, "importable": bool}."""
    if isinstance(law, Law):
        return {"callable": law.reference, "formula": law.formula,
                "importable": law.importable}
    return list(law) if isinstance(law, tuple) else law


def resolve_law(reference):
    """The function named ``"module:qualname"``, or None when it cannot be found: the
    module imported (``__main__`` only as this session's), the names followed."""
    import importlib
    import sys

    module, _, qualname = str(reference).partition(":")
    if not module or not qualname or "<" in qualname:
        return None
    try:
        obj = sys.modules.get(module) or (None if module == "__main__" else
                                          importlib.import_module(module))
        for part in qualname.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError, ValueError):
        return None
    return obj if callable(obj) else None


def parse_law(path, law):
    """``(factor_name, kind)`` with kind "linear", "power" or a :class:`Law`."""
    if isinstance(law, str):
        return law, "linear"
    if isinstance(law, Law):
        return None, law
    if callable(law):
        return None, Law(law)
    if isinstance(law, (tuple, list)) and len(law) == 2 and callable(law[0]) \
            and isinstance(law[1], str):
        return None, Law(law[0], law[1])
    if isinstance(law, (tuple, list)) and len(law) == 2 and isinstance(law[0], str) \
            and law[1] in ("linear", "power"):
        return law[0], law[1]
    raise ValueError(f"scale[{path!r}] = {law!r} is not a law: give a factor name "
                     "(linear: base x factor), (name, \"power\") (base x factor ** exponent, "
                     "the exponent fitted), a callable (base, factors) -> value, or "
                     "(callable, \"formula\")")


@dataclass
class StudyMap:
    """The study's unknowns z and each record's theta_k(z).

    Attributes
    ----------
    names : list of str
        Of z: shared paths, bases (scaled paths), exponents (``"path^factor"``), then per
        record ``"name:path"`` (and its fitted linear coefficients).
    z0, lower, upper : ndarray
        Start and bounds of z.
    rules : list of list
        Per record, per entry of theta_k: ("z", i) | ("linear", i, f) |
        ("power", i, e, f) | ("law", i, callable, factors, step).
    kinds : dict
        Study name -> "shared", "base", "exponent" or "record".
    laws : dict
        Scalar scaled path -> (factor name or None, "linear" | "power" | callable,
        exponent name or None).
    """

    names: list = field(default_factory=list)
    z0: list = field(default_factory=list)
    lower: list = field(default_factory=list)
    upper: list = field(default_factory=list)
    rules: list = field(default_factory=list)
    kinds: dict = field(default_factory=dict)
    laws: dict = field(default_factory=dict)

    def add(self, name, value, lo, hi, kind) -> int:
        self.names.append(name)
        self.z0.append(float(value))
        self.lower.append(float(lo))
        self.upper.append(float(hi))
        self.kinds[name] = kind
        return len(self.names) - 1

    def theta(self, k, z) -> np.ndarray:
        """theta_k at z."""
        return np.array([_value(rule, z) for rule in self.rules[k]])

    def derivative(self, k, z) -> np.ndarray:
        """G_k = d theta_k / d z, shape (len(theta_k), len(z))."""
        G = np.zeros((len(self.rules[k]), len(z)))
        for j, rule in enumerate(self.rules[k]):
            kind, i = rule[0], rule[1]
            if kind == "z":
                G[j, i] = 1.0
            elif kind == "linear":
                G[j, i] = rule[2]
            elif kind == "power":
                e, f = z[rule[2]], rule[3]
                G[j, i] = f ** e
                G[j, rule[2]] = z[i] * f ** e * np.log(f)
            else:
                law, factors, h = rule[2], rule[3], rule[4]
                G[j, i] = (law(z[i] + h, factors) - law(z[i] - h, factors)) / (2 * h)
        return G


def _value(rule, z) -> float:
    kind, i = rule[0], rule[1]
    if kind == "z":
        return float(z[i])
    if kind == "linear":
        return float(z[i] * rule[2])
    if kind == "power":
        return float(z[i] * rule[3] ** z[rule[2]])
    return float(rule[2](float(z[i]), rule[3]))


def build_map(records, forwards, starts, shared, scale, start=None) -> StudyMap:
    """The StudyMap of ``records`` with their Forward maps and start vectors theta_k.

    Parameters
    ----------
    records : list of Record
    forwards : list of Forward
        One per record; their ``names`` give theta_k's entries, ``lower``/``upper`` of
        their phys part come from ``bounds`` below.
    starts : list of (theta0, lo, hi)
        Each record's start vector (physical parameters and fitted linear coefficients)
        and the bounds of its physical parameters.
    shared : sequence of str
    scale : dict path -> law
    start : dict study name -> value, optional
        Overrides of the start (e.g. the base of a callable law).

    Raises
    ------
    ValueError
        A shared or scaled path that is not free, in both, or a factor a record lacks.
    """
    scene = records[0].scene
    phys = [list(f.names[:f.n_phys]) for f in forwards]
    shared_s = {p: d for d in shared for p in _scalar(scene, d, phys[0], "shared")}
    scaled_s = {p: (d, *parse_law(d, law)) for d, law in scale.items()
                for p in _scalar(scene, d, phys[0], "scale")}
    both = sorted(set(shared_s) & set(scaled_s))
    if both:
        raise ValueError(f"{', '.join(both)} is both shared and scaled: choose one")
    for k, names in enumerate(phys):
        if names != phys[0]:
            raise ValueError(f"record {records[k].name!r} has other free parameters "
                             f"({', '.join(names)}) than {records[0].name!r}: free, tie and "
                             "cross-sections must match for shared or scaled parameters")
    m = StudyMap(rules=[[None] * len(f.names) for f in forwards])
    rows = {p: j for j, p in enumerate(phys[0])}
    for p in shared_s:
        j = rows[p]
        vals = [s[0][j] for s in starts]
        i = m.add(p, np.mean(vals), max(s[1][j] for s in starts), min(s[2][j] for s in starts),
                  "shared")
        for k in range(len(records)):
            m.rules[k][j] = ("z", i)
    exponents = {}
    for p, (decl, fname, kind) in scaled_s.items():
        _scaled(m, p, decl, fname, kind, rows[p], records, starts, exponents)
    for k, (rec, fwd) in enumerate(zip(records, forwards)):
        for j, p in enumerate(fwd.names):
            if m.rules[k][j] is None:
                lo, hi = (starts[k][1][j], starts[k][2][j]) if j < fwd.n_phys else \
                    (-np.inf, np.inf)
                m.rules[k][j] = ("z", m.add(f"{rec.name}:{p}", starts[k][0][j], lo, hi,
                                            "record"))
    for name, value in (start or {}).items():
        if name not in m.names:
            raise ValueError(f"start names {name!r}, which is not a parameter of the study "
                             f"({', '.join(m.names)})")
        m.z0[m.names.index(name)] = require_number(f"start[{name!r}]", value)
    return m


def _scalar(scene, decl, phys, what) -> list[str]:
    cams = [p for p in phys if p.endswith(".blur_mm") and p == decl]
    out = cams or expand(scene, decl)
    missing = [p for p in out if p not in phys]
    if missing:
        raise ValueError(f"{what} names {decl!r}, which is not free (free: "
                         f"{', '.join(phys)})")
    return out


def _factor(rec, fname, path, positive=False) -> float:
    if fname not in rec.factors:
        raise ValueError(f"scale[{path!r}] uses the factor {fname!r}, which record "
                         f"{rec.name!r} does not give (its factors: "
                         f"{', '.join(rec.factors) or 'none'})")
    f = float(rec.factors[fname])
    if positive:
        return require_number(f"record {rec.name!r} factor {fname!r}", f, 0, lo_open=True)
    if f == 0:
        raise ValueError(f"record {rec.name!r} factor {fname!r} = 0 cannot scale {path!r}: "
                         "a linear law needs a non-zero factor")
    return f


def _scaled(m, p, decl, fname, kind, j, records, starts, exponents):
    """Add the base (and exponent) of the scalar scaled path ``p`` (row j of theta_k)."""
    vals = np.array([s[0][j] for s in starts])
    if isinstance(kind, Law):
        lo, hi = starts[0][1][j], starts[0][2][j]
        i = m.add(p, vals[0], lo, hi, "base")
        h = 1e-6 * max(abs(vals[0]), 1.0)
        for k, rec in enumerate(records):
            m.rules[k][j] = ("law", i, kind, dict(rec.factors), h)
        m.laws[p] = (None, kind, None)
        return
    f = np.array([_factor(r, fname, decl, positive=kind == "power") for r in records])
    if kind == "linear":
        ends = [sorted((s[1][j] / fk, s[2][j] / fk)) for s, fk in zip(starts, f)]
        lo, hi = max(e[0] for e in ends), min(e[1] for e in ends)
        i = m.add(p, np.clip(np.mean(vals / f), lo, hi), lo, hi, "base")
        for k in range(len(records)):
            m.rules[k][j] = ("linear", i, float(f[k]))
        m.laws[p] = (fname, "linear", None)
        return
    ename = f"{decl}^{fname}"
    if ename not in exponents:
        exponents[ename] = m.add(ename, 1.0, *EXPONENT_RANGE, "exponent")
    e = exponents[ename]
    i = m.add(p, np.mean(vals / f), starts[0][1][j], starts[0][2][j], "base")
    for k in range(len(records)):
        m.rules[k][j] = ("power", i, e, float(f[k]))
    m.laws[p] = (fname, "power", ename)


def restore_laws(laws, values, record_values, factors, given=None) -> tuple[dict, list]:
    """The callable laws of a saved study, found again: ({path: Law}, notes).

    Parameters
    ----------
    laws : dict
        study.json's ``laws`` (path -> {"law", "callable", "formula", ...}).
    values : dict
        The study's saved values (the bases).
    record_values : dict
        Record name -> its saved values (the law's value there).
    factors : dict
        Record name -> its factors.
    given : dict path -> callable, optional
        The user's functions; otherwise each is looked up by its qualified name
        (:func:`resolve_law`).

    A function restored must give every record's saved value at the saved base; one that
    does not is not the law that was fitted (``given``: ValueError; found by its name: a
    note). A law not restored is a note saying why: its values and error bars are the
    saved ones, but nothing can evaluate it again.
    """
    given = dict(given or {})
    callables = {p: e for p, e in laws.items() if e.get("law") == "callable"}
    unknown = sorted(set(given) - set(callables))
    if unknown:
        raise ValueError(f"laws names {', '.join(unknown)}, which is not a callable law of "
                         f"the study ({', '.join(callables) or 'none'})")
    out, notes = {}, []
    for path, entry in callables.items():
        ref = entry.get("callable", "?")
        fn = given.get(path) or resolve_law(ref)
        if fn is None:
            why = ("a lambda or a function local to another cannot be found by its name"
                   if "<" in ref else "it is not importable here")
            notes.append(f"the law of {path} ({ref}) is not restored: {why}; the values and "
                         "error bars are the saved ones, but the law cannot be evaluated "
                         f"again (load_study(folder, laws={{{path!r}: function}}) restores "
                         "it)")
            continue
        law = Law(fn, entry.get("formula"))
        for rec, fac in factors.items():
            want = record_values[rec][path]
            got = float(law(values[path], fac))
            if not np.isclose(got, want, rtol=1e-9, atol=1e-12):
                msg = (f"the law of {path} ({law.reference}) gives {got:.10g} for record "
                       f"{rec!r} at the saved base {values[path]:.10g}; the study saved "
                       f"{want:.10g}: it is not the law that was fitted")
                if path in given:
                    raise ValueError(f"laws[{path!r}]: {msg}")
                notes.append(msg + "; not restored")
                break
        else:
            out[path] = law
    return out, notes
