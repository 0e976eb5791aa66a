"""The parts of a fit's request as values: :class:`Free` (the fitted parameters, their ties,
bounds and steps), :class:`Polish`, :class:`FitLimits`, and the typed record of what was
asked, :class:`FitSettings` (``FitResult.settings``, saved in fit.json and read back by
:func:`~mol_drum.inverse.fit_folder.load_fit`).

:func:`from_flat_keywords` and :func:`free_of` are the one place where the flat keywords of
the former ``fit`` signature (``scheme=``, ``polish_scheme=``, ``max_nfev=``, ``tie=``,
...) become these objects, with a ``DeprecationWarning``.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass, field

from .._checks import require_flag, require_interval, require_number
from ..analysis.diagram import Diagram
from ..numerics.grid import DEFAULT_GRID, Grid
from ..numerics.method import Solver
from ..numerics.schemes import DEFAULT_SCHEME
from ..run.solve import SHORTHANDS, solver_of
from .photometry import Photometry

__all__ = ["Free", "Polish", "FitLimits", "FitSettings", "from_flat_keywords", "free_of",
           "check_fit_options", "DEFAULT_FREE", "DEFAULT_TIE", "FIT_GRID", "FIT_SCHEME",
           "FIT_SOLVER", "POLISH_GRID", "POLISH_SCHEME", "TIME_BUDGET_S"]

#: What a fit frees by default: D_x^s, the flow's coefficients A_k and B_k, and the layer
#: thickness h.
DEFAULT_FREE = ("diffusion.surface_axial", "flow.A", "flow.B", "geometry.surface_thickness")
#: The paper's tie D_r^s = D_x^s, a fit's default (dropped when D_r^s itself is freed).
DEFAULT_TIE = {"diffusion.surface_radial": "diffusion.surface_axial"}

#: Measured fit-grade defaults (the feasibility study, ``studies/inverse-fit.md``): the fit
#: on 172 x (6 + 4) cells with the linear ``kappa`` scheme; the check and polish on the
#: default solve's grid and scheme, 600 x (28 + 21) ``rational3`` (the former
#: 345 x (16 + 12) ``vanleer`` left D 0.3 % low, 2 of its sd, on a camera-free record).
FIT_GRID, FIT_SCHEME = Grid(172, 6, 4), "kappa"
FIT_SOLVER = Solver(scheme=FIT_SCHEME, rtol=1e-3)
POLISH_GRID, POLISH_SCHEME = DEFAULT_GRID, DEFAULT_SCHEME

#: Default wall-time budget of a fit (s): a start so bad that every solve is stiff ends
#: with a message instead of running for hours (a normal 12-parameter fit: 5-25 s).
TIME_BUDGET_S = 600.0


@dataclass(frozen=True)
class Free:
    """The fitted parameters and their settings: what a fit varies (``fit(free=...)``).

    Parameters
    ----------
    paths : str or sequence of str
        Dotted paths (``"flow.A"``: all its entries); any numeric scene parameter, and
        ``"photometry.blur_mm"`` / ``"cross_section.blur_mm"`` (the cameras' blur, mm).
        Default :data:`DEFAULT_FREE`.
    tie : dict target -> source, optional
        Kept equal to their source (neither free). None (default): :data:`DEFAULT_TIE`,
        D_r^s = D_x^s, without the ties whose target is itself among ``paths``; ``{}``: none.
    bounds : dict path -> (low, high), optional
        Override the physical bounds of scene parameters (a tuple field's path: all its
        entries); checked against the scene's valid ranges when the fit starts.
    steps : dict path -> float, optional
        Override the absolute forward-difference steps (> 0, in the parameter's unit).

    The settings that belong to a parameter travel with it, as in lmfit's ``Parameters``:
    ``fit(d, free=Free(("flow.A", "geometry.surface_thickness"), bounds={...}))``. A plain
    sequence of paths (``fit(free=("flow.A",))``) is ``Free(paths)``.
    """

    paths: tuple = DEFAULT_FREE
    tie: dict | None = None
    bounds: dict | None = None
    steps: dict | None = None

    def __post_init__(self):
        paths = (self.paths,) if isinstance(self.paths, str) else self.paths
        try:
            paths = tuple(paths)
        except TypeError:
            raise ValueError(f"free must be dotted paths (str), got {self.paths!r}") from None
        if not paths or not all(isinstance(p, str) for p in paths):
            raise ValueError(f"free must name at least one parameter by its dotted path "
                             f"(str), got {self.paths!r}")
        for path in paths:
            if path.split(".")[0] == "observe" or path in ("duration", "initial.count"):
                raise ValueError(f"free = {path!r} is not a physical parameter of the drum: "
                                 "a fit frees geometry, flow, diffusion or the initial "
                                 "pulses' positions and widths, not what is observed or for "
                                 "how long")
        tie = self.tie
        if tie is None:
            tie = {t: src for t, src in DEFAULT_TIE.items() if t not in paths}
        if not isinstance(tie, dict) or not all(isinstance(k, str) and isinstance(v, str)
                                                for k, v in tie.items()):
            raise ValueError(f"tie must be a dict {{target path: source path}}, got {tie!r}")
        bounds, steps = ({} if v is None else v for v in (self.bounds, self.steps))
        for name, value in (("bounds", bounds), ("steps", steps)):
            if not isinstance(value, dict):
                raise ValueError(f"{name} must be a dict {{path: "
                                 f"{'(low, high)' if name == 'bounds' else 'absolute step'}}}, "
                                 f"got {value!r}")
        bounds = {k: require_interval(f"bounds[{k!r}]", v) for k, v in bounds.items()}
        steps = {k: require_number(f"steps[{k!r}]", h, 0, lo_open=True)
                 for k, h in steps.items()}
        for name, value in (("paths", paths), ("tie", dict(tie)), ("bounds", bounds),
                            ("steps", steps)):
            object.__setattr__(self, name, value)


@dataclass(frozen=True)
class Polish:
    """The finer-grid check of a fit's optimum and its Gauss-Newton polish.

    Parameters
    ----------
    grid : Grid
        Default the default solve's, 600 x (28 + 21) cells
        (:data:`mol_drum.numerics.grid.DEFAULT_GRID`).
    solver : Solver or None
        The check's method; None (default): the fit's Solver with the default scheme
        "rational3" (its integrator, options and tolerances kept).
    steps : int
        At most this many Gauss-Newton steps with the polish grid's own Jacobian
        (sensitivities), projected on the bounds, kept while the fine-grid cost drops
        (default 2; 0: check only). A polish that stops before it converges says so, and
        the error bars include the step it did not take.

    ``fit(polish=None)`` skips the check (and warns that the coarse grid's bias is unknown).
    """

    grid: Grid = POLISH_GRID
    solver: Solver | None = None
    steps: int = 2

    def __post_init__(self):
        if not isinstance(self.grid, Grid):
            raise ValueError(f"Polish grid must be a Grid, got {type(self.grid).__name__}")
        if self.solver is not None and not isinstance(self.solver, Solver):
            raise ValueError("Polish solver must be a Solver or None, got "
                             f"{type(self.solver).__name__}")
        object.__setattr__(self, "steps", require_number("polish_steps", self.steps, 0,
                                                         integer=True))

    def solver_for(self, fit_solver: Solver) -> Solver:
        """The Solver of the check for a fit solved with ``fit_solver``."""
        if self.solver is not None:
            return self.solver
        return dataclasses.replace(fit_solver, scheme=POLISH_SCHEME)


@dataclass(frozen=True)
class FitLimits:
    """What the optimiser may spend.

    Parameters
    ----------
    max_nfev : int
        Residual evaluations of the optimiser (default 30).
    time_budget_s : float or None
        Wall time (s) after which no new solve starts (default 600); the fit then ends, not
        converged, with a message. None: no limit.
    basins : bool
        Profile the cost over the layer thickness for a second basin (default True, when
        the thickness is free: 5 coarse solves).
    broyden : bool
        The optimiser's Jacobians after the first are Broyden updates, no solves (default
        True); the error bars always use finite differences at the optimum.
    """

    max_nfev: int = 30
    time_budget_s: float | None = TIME_BUDGET_S
    basins: bool = True
    broyden: bool = True

    def __post_init__(self):
        object.__setattr__(self, "max_nfev", require_number("max_nfev", self.max_nfev, 1,
                                                            integer=True))
        if self.time_budget_s is not None:
            object.__setattr__(self, "time_budget_s", float(require_number(
                "time_budget_s", self.time_budget_s, 0, lo_open=True, unit="s")))
        for name in ("basins", "broyden"):
            object.__setattr__(self, name, require_flag(name, getattr(self, name)))


@dataclass(frozen=True)
class FitSettings:
    """What a fit was asked: ``FitResult.settings`` (what it found is
    ``FitResult.diagnostics``).

    Attributes
    ----------
    free : tuple of str
        The fitted parameters (scene paths, then the cameras' blurs).
    tie : dict target -> source
    bounds : dict name -> (low, high)
        None for an unbounded side.
    start : dict name -> float
        The start values.
    photometry : Photometry
        The diagram's camera.
    grid : Grid
    solver : Solver
        The fit's solves.
    polish : Polish or None
        With its Solver resolved (never None inside).
    limits : FitLimits
    section_photometry : Photometry or None
        The cross-section's camera, in a joint fit.
    section_t_h : float or None
        The cross-section's time (h).
    """

    free: tuple
    tie: dict
    bounds: dict
    start: dict
    photometry: Photometry
    grid: Grid
    solver: Solver
    polish: Polish | None
    limits: FitLimits = field(default_factory=FitLimits)
    section_photometry: Photometry | None = None
    section_t_h: float | None = None

    def to_dict(self) -> dict:
        """Plain JSON data; the flat keys of the former settings dict are kept for readers
        of fit.json (``polish`` is the polish grid, ``polish_steps``, ``time_budget_s``)."""
        p = self.polish
        out = {"free": list(self.free), "tie": dict(self.tie),
               "bounds": {k: list(v) for k, v in self.bounds.items()},
               "start": dict(self.start), "photometry": self.photometry.to_dict(),
               "grid": self.grid.to_dict(), "solver": self.solver.to_dict(),
               "polish": None if p is None else p.grid.to_dict(),
               "polish_solver": None if p is None else p.solver.to_dict(),
               "polish_steps": None if p is None else p.steps,
               "limits": dataclasses.asdict(self.limits),
               "time_budget_s": self.limits.time_budget_s}
        if self.section_photometry is not None:
            out["cross_section_photometry"] = self.section_photometry.to_dict()
        if self.section_t_h is not None:
            out["cross_section_t_h"] = self.section_t_h
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "FitSettings":
        """From :meth:`to_dict`, or from the settings dict of a fit saved before (its
        solver as ``scheme``/``rtol`` or ``solver``, the polish as a grid and a scheme)."""
        solver = Solver.from_dict(d["solver"]) if isinstance(d.get("solver"), dict) else \
            Solver(scheme=d.get("scheme", "kappa"), rtol=d.get("rtol", 1e-3))
        polish = None
        if d.get("polish"):
            if isinstance(d.get("polish_solver"), dict):
                fine = Solver.from_dict(d["polish_solver"])
            else:
                fine = dataclasses.replace(solver, scheme=d.get("polish_scheme")
                                           or "vanleer")    # the default of then
            polish = Polish(Grid(**d["polish"]), fine, d.get("polish_steps", 2))
        limits = d.get("limits") or {"time_budget_s": d.get("time_budget_s", TIME_BUDGET_S)}
        section = d.get("cross_section_photometry")
        return cls(free=tuple(d.get("free", ())), tie=dict(d.get("tie") or {}),
                   bounds={k: tuple(v) for k, v in d.get("bounds", {}).items()},
                   start=dict(d.get("start", {})),
                   photometry=Photometry(**d.get("photometry", {})),
                   grid=Grid(**d.get("grid", FIT_GRID.to_dict())), solver=solver, polish=polish,
                   limits=FitLimits(**limits),
                   section_photometry=None if section is None else Photometry(**section),
                   section_t_h=d.get("cross_section_t_h"))

    @classmethod
    def split(cls, d: dict) -> tuple["FitSettings", dict]:
        """The settings and the diagnostics of a former settings dict, which kept both."""
        settings = cls.from_dict(d)
        known = set(settings.to_dict()) | {"scheme", "rtol", "polish_scheme"}
        return settings, {k: v for k, v in d.items() if k not in known}

    def fitted_method(self) -> tuple[Grid, Solver]:
        """The grid and Solver the fitted values hold for: the polish's, else the fit's."""
        if self.polish is not None:
            return self.polish.grid, self.polish.solver
        return self.grid, self.solver

    def __getitem__(self, key):
        """Deprecated: the former dict's keys (``settings["free"]``)."""
        warnings.warn("FitResult.settings is a FitSettings: read its attributes "
                      "(settings.free) or FitResult.diagnostics", DeprecationWarning,
                      stacklevel=2)
        return self.to_dict()[key]


#: The former flat keywords of ``fit`` -> where they went.
FLAT = {"scheme": "solver", "integrator": "solver", "rtol": "solver", "atol": "solver",
        "polish_scheme": "polish", "polish_steps": "polish",
        "cross_section_photometry": "cross_section", "max_nfev": "limits",
        "time_budget_s": "limits", "basins": "limits", "broyden": "limits",
        "tie": "free", "bounds": "free", "steps": "free"}

#: The former flat keywords that went into :class:`Free`.
FREE_FLAT = ("tie", "bounds", "steps")


def from_flat_keywords(flat: dict, solver, polish, cross_section, limits):
    """The fit's (Solver, Polish or None, (CrossSection, Photometry) or None, FitLimits)
    from its component arguments and the deprecated flat keywords ``flat``.

    ``polish`` may also be a Grid (deprecated), ``cross_section`` a CrossSection or a
    ``(CrossSection, Photometry)`` pair.

    Raises
    ------
    TypeError
        A keyword that ``fit`` never took.
    ValueError
        A bad value (naming it).
    """
    unknown = sorted(set(flat) - set(FLAT))
    if unknown:
        raise TypeError(f"fit() got unexpected keyword argument(s) {unknown}")
    if flat:
        moved = ", ".join(f"{k}= -> {FLAT[k]}=" for k in sorted(flat))
        warnings.warn(f"the fit's flat keywords are deprecated: {moved} (Free, Solver, "
                      "Polish, (CrossSection, Photometry), FitLimits)", DeprecationWarning,
                      stacklevel=3)
    solver = solver_of(FIT_SOLVER if solver is None else solver,
                       **{k: flat[k] for k in SHORTHANDS if k in flat})
    if isinstance(polish, Grid):
        if "polish_scheme" not in flat and "polish_steps" not in flat:
            warnings.warn("fit(polish=Grid) is deprecated: polish=Polish(grid)",
                          DeprecationWarning, stacklevel=3)
        polish = Polish(grid=polish)
    if polish is not None and not isinstance(polish, Polish):
        raise ValueError(f"polish must be a Polish or None, got {type(polish).__name__}")
    if polish is not None:
        fine = polish.solver_for(solver)
        if "polish_scheme" in flat:
            fine = solver_of(fine, scheme=flat["polish_scheme"])
        polish = Polish(polish.grid, fine, flat.get("polish_steps", polish.steps))
    if isinstance(cross_section, tuple):
        cross_section, section_photometry = cross_section
    else:
        section_photometry = flat.get("cross_section_photometry")
    if cross_section is not None:
        section_photometry = section_photometry or Photometry()
        if not isinstance(section_photometry, Photometry):
            raise ValueError("the cross-section's photometry must be a Photometry, got "
                             f"{type(section_photometry).__name__}")
        cross_section = (cross_section, section_photometry)
    if limits is None:
        limits = FitLimits()
    if not isinstance(limits, FitLimits):
        raise ValueError(f"limits must be a FitLimits, got {type(limits).__name__}")
    over = {k: flat[k] for k in ("max_nfev", "time_budget_s", "basins", "broyden")
            if k in flat}
    return solver, polish, cross_section, dataclasses.replace(limits, **over)


def free_of(free, flat: dict) -> Free:
    """The fit's :class:`Free` from its ``free=`` (a Free, or a path or sequence of paths)
    and the deprecated flat ``tie=``, ``bounds=``, ``steps=`` in ``flat`` (the warning is
    :func:`from_flat_keywords`'s). A flat ``tie=None`` meant no tie, as ``Free(tie={})``.

    Raises
    ------
    ValueError
        A bad value (naming it), or a flat keyword beside ``free=Free(...)``.
    """
    over = {k: flat[k] for k in FREE_FLAT if k in flat}
    if "tie" in over and over["tie"] is None:
        over["tie"] = {}
    if isinstance(free, Free):
        if over:
            raise ValueError(f"give {', '.join(sorted(over))} to free=Free(...), not beside it")
        return free
    return Free(free, **over)


def check_fit_options(diagram, photometry, *, executor=None, progress=None):
    """The fit's options, before any solve: each refusal a ValueError naming the option
    (the Free, Solver, Polish and FitLimits check themselves)."""
    if not isinstance(diagram, Diagram):
        raise ValueError(f"diagram must be a Diagram, got {type(diagram).__name__}")
    if not isinstance(photometry, Photometry):
        raise ValueError(f"photometry must be a Photometry, got {type(photometry).__name__}")
    if executor is not None and not callable(getattr(executor, "submit", None)):
        raise ValueError(f"executor must be None or a concurrent.futures.Executor (with "
                         f"submit), got {type(executor).__name__}")


def finite_or_none(v) -> float | None:
    """A bound as JSON writes it: None for an infinite side."""
    return float(v) if math.isfinite(v) else None
