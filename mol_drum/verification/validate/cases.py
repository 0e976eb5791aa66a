"""The cases of ``python -m mol_drum.validate``: each measures one figure and judges it.

Every case is a function ``case(ctx, ...) -> Row`` of a :class:`Context` (the mode's grids
and a memo of runs shared between cases and figures). The registry, the table and the
command line are in :mod:`mol_drum.validate`; the figures in :mod:`mol_drum._validation_plots`.

Norms: :func:`mol_drum.metrics.relative_l2`, sqrt(sum w (a - b)^2 / sum w b^2),
volume-weighted (w = cell volumes, mm^3) for fields phi(r, x) and uniformly weighted for the
surface diagram (uniform x cells and sample times). Observed orders are log2 of the ratio of successive errors under
halving of every spacing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy import integrate, optimize, special
from scipy.optimize import curve_fit
from scipy.signal import find_peaks

from .. import baseline
from ...numerics.grid import Grid
from ...analysis.metrics import relative_l2
from ...numerics.operator import SCHEMES, assemble
from ...model.params import Diffusion, Observe, Pulses, SurfaceFlow
from ...model.scene import Scene
from ...run.solve import solve

__all__ = ["Row", "Settings", "Context", "QUICK", "FULL", "observed_orders"]

NO_FLOW = SurfaceFlow(A=(0.0,), B=(0.0,))

#: Conservation bound on the relative tracer drift of the method of lines (issue 3).
CONSERVATION_BOUND = 1e-10


@dataclass
class Row:
    """One line of the validation table.

    Attributes
    ----------
    name : str
    value : float
        The measured figure.
    threshold : str
        What it is compared with, e.g. "<= 1e-10" ("info" for a figure reported only).
    passed : bool
    detail : str
        The numbers behind the figure (errors per level, units).
    """

    name: str
    value: float
    threshold: str
    passed: bool
    detail: str = ""


@dataclass(frozen=True)
class Settings:
    """Grids and sizes of one mode of the suite (cell counts; durations in h)."""

    name: str
    conservation_grid: Grid
    random_scenes: int
    agreement_levels: tuple          # refinement factors m of Grid(69 m, 9 m, 2 m)
    stall_levels: tuple              # m of Grid(69 m, 4 m, 3 m), the default grid's shape
    axial_levels: tuple              # nx of the axial cosine mode
    radial_levels: tuple             # m of Grid(1, 4 m, 3 m) for the Bessel mode
    mms_levels: tuple                # m of Grid(12 m, 4 m, 2 m)
    symmetry_grid: Grid
    bounded_grid: Grid
    paper_grid: Grid
    readback_grid: Grid


QUICK = Settings("quick", conservation_grid=Grid(46, 4, 3), random_scenes=2,
                 agreement_levels=(1, 2, 4), stall_levels=(1, 2), axial_levels=(23, 46, 92),
                 radial_levels=(1, 2, 4), mms_levels=(1, 2, 4), symmetry_grid=Grid(46, 4, 3),
                 bounded_grid=Grid(69, 9, 2), paper_grid=Grid(138, 8, 6),
                 readback_grid=Grid(345, 2, 2))

FULL = Settings("full", conservation_grid=Grid(345, 16, 12), random_scenes=6,
                agreement_levels=(1, 2, 4, 8), stall_levels=(1, 2, 4),
                axial_levels=(23, 46, 92, 184), radial_levels=(1, 2, 4, 8),
                mms_levels=(1, 2, 4, 8), symmetry_grid=Grid(138, 8, 6),
                bounded_grid=Grid(276, 36, 8), paper_grid=Grid(345, 16, 12),
                readback_grid=Grid(690, 2, 2))


@dataclass
class Context:
    """What the cases share: the mode's settings, a memo of runs, data for the figures."""

    settings: Settings
    runs: dict = field(default_factory=dict)
    figures: dict = field(default_factory=dict)

    def mol(self, scene: Scene, grid: Grid, scheme: str = "upwind", **options):
        """``mol_drum.solve`` of the arguments, computed once."""
        key = ("mol", scene, grid, scheme, tuple(sorted(options.items())))
        if key not in self.runs:
            self.runs[key] = solve(scene, grid, scheme=scheme, **options)
        return self.runs[key]

    def fd(self, scene: Scene, grid: Grid):
        """``mol_drum.baseline.solve`` of the arguments, computed once."""
        key = ("fd", scene, grid)
        if key not in self.runs:
            self.runs[key] = baseline.solve(scene, grid)
        return self.runs[key]


# ---------------------------------------------------------------------------- helpers

def observed_orders(errors) -> np.ndarray:
    """log2(e_l / e_{l+1}) for errors at successive halvings of the spacing."""
    e = np.asarray(errors, float)
    return np.log2(e[:-1] / e[1:])


def _fmt(values, spec=".3g"):
    return ", ".join(format(float(v), spec) for v in values)


def _order_row(name, errors, expected, tol, detail_prefix, what):
    rates = observed_orders(errors)
    value = float(rates[-1])
    passed = bool(np.all(np.diff(errors) < 0) and value >= expected - tol)
    return Row(name, value, f">= {expected - tol:g} (order {expected})", passed,
               f"{what} {_fmt(errors)}; orders {_fmt(rates, '.2f')}{detail_prefix}")


def _scheme_orders():
    return {name: (s.order, s.bounded, s.is_linear) for name, s in SCHEMES.items()}


def random_scene(rng) -> Scene:
    """A random flow, diffusion and pulse train (as in the conservation tests)."""
    return Scene(flow=SurfaceFlow(A=rng.normal(0, 15, 4), B=rng.normal(0, 5, 4)),
                 diffusion=Diffusion(*rng.uniform(0, 60, 2), *rng.uniform(0, 5, 2),
                                     interface=str(rng.choice(["harmonic", "arithmetic"]))),
                 initial=Pulses(count=int(rng.integers(1, 9)), width=rng.uniform(2, 20),
                                edge=rng.uniform(0, 2)))


# ---------------------------------------------------------------------------- 1. conservation

def conservation(ctx: Context, scheme: str) -> Row:
    """Relative tracer drift over 5 h, paper scene and random scenes (MOL, bound 1e-10)."""
    s = ctx.settings
    rng = np.random.default_rng(2024)
    runs = [("paper", Scene.paper(), s.conservation_grid)]
    for i in range(s.random_scenes):
        grid = Grid(int(rng.integers(20, 120)), int(rng.integers(1, 8)),
                    int(rng.integers(1, 8)))
        runs.append((f"random{i}", random_scene(rng), grid))
    drifts = []
    for label, scene, grid in runs:
        res = ctx.mol(scene, grid, scheme)
        drifts.append(res.mass_drift)
        if label == "paper":
            ctx.figures.setdefault("drift", {})[f"MOL {scheme}"] = (res.mass_times,
                                                                    _drift_curve(res))
    worst = float(np.max(drifts))
    return Row(f"conservation[{scheme}]", worst, f"<= {CONSERVATION_BOUND:g}",
               bool(worst <= CONSERVATION_BOUND),
               f"max |M(t)-M(0)|/M(0) over 5 h: paper {drifts[0]:.2e}, "
               f"{len(drifts) - 1} random scenes max {max(drifts[1:], default=0):.2e}")


def baseline_drift(ctx: Context) -> Row:
    """The baseline's drift (advective form) falls with refinement on equal layer spacings."""
    drifts = []
    for m in ctx.settings.agreement_levels:
        res = ctx.fd(Scene.paper(), Grid(69 * m, 9 * m, 2 * m))
        drifts.append(res.mass_drift)
        ctx.figures.setdefault("drift", {})[f"baseline 69x(9+2) x{m}"] = (
            res.mass_times, _drift_curve(res))
    rates = observed_orders(drifts)
    return Row("conservation[baseline]", float(rates[-1]), ">= 0.5 (order 1)",
               bool(np.all(np.diff(drifts) < 0) and rates[-1] >= 0.5),
               f"drift over 5 h on Grid(69m, 9m, 2m), m={list(ctx.settings.agreement_levels)}:"
               f" {_fmt(drifts)}; orders {_fmt(rates, '.2f')} (not conservative, by design)")


def baseline_stall(ctx: Context) -> Row:
    """Reported, not judged: with unequal layer spacings the baseline drift stalls."""
    drifts = [ctx.fd(Scene.paper(), Grid(69 * m, 4 * m, 3 * m)).mass_drift
              for m in ctx.settings.stall_levels]
    rates = observed_orders(drifts)
    return Row("baseline-drift[16:12 shape]", float(rates[-1]), "info", True,
               f"drift on Grid(69m, 4m, 3m) (h_i/h_s = 3.4), m={list(ctx.settings.stall_levels)}"
               f": {_fmt(drifts)}; orders {_fmt(rates, '.2f')}: the advective form across r_b "
               "weights upwelling inflow by 2h_s/(h_i+h_s) (see mol_drum.baseline)")


def _drift_curve(res):
    return (res.mass - res.mass[0]) / res.mass[0]


# ---------------------------------------------------------------------------- 2. agreement

def agreement(ctx: Context, scheme: str) -> Row:
    """MOL vs baseline on the paper scene: diagram and 5 h cross-section, shrinking at order ~1.

    The baseline is first-order upwind. Against MOL upwind (the same order and the same
    upwinding) both the surface diagram and the whole 5 h section must converge together.
    Against a higher-order scheme the section's difference is the baseline's own error in
    the non-diffusive inner layer, where the 5 mm pulses stay sharp and first-order upwind
    converges at a fractional rate, so only the diagram (the diffusive surface, what the
    paper compares) is judged there and the section is reported.
    """
    levels = ctx.settings.agreement_levels
    diag, xsec = [], []
    for m in levels:
        grid = Grid(69 * m, 9 * m, 2 * m)
        mol, fd = ctx.mol(Scene.paper(), grid, scheme), ctx.fd(Scene.paper(), grid)
        vol = grid.build(Scene.paper().geometry).volumes
        diag.append(relative_l2(fd.diagram, mol.diagram))
        xsec.append(relative_l2(fd.final, mol.final, vol))
        if scheme == "upwind" and m == levels[-1]:
            ctx.figures["agreement_runs"] = (mol, fd)
    h = [345.0 / (69 * m) for m in levels]
    ctx.figures.setdefault("agreement", {})[scheme] = (h, diag, xsec)
    rd, rx = observed_orders(diag), observed_orders(xsec)
    like_for_like = SCHEMES[scheme].order == 1
    judged = [(diag, rd)] + ([(xsec, rx)] if like_for_like else [])
    value = float(min(r[-1] for _, r in judged))
    shrinking = all(bool(np.all(np.diff(e) < 0)) for e, _ in judged)
    threshold = ">= 0.5, diagram and section" if like_for_like else \
        ">= 0.5, diagram (section: info)"
    return Row(f"agreement[{scheme}]", value, threshold, shrinking and value >= 0.5,
               f"rel. L2 MOL-baseline on Grid(69m, 9m, 2m), m={list(levels)}: diagram "
               f"{_fmt(diag)} (orders {_fmt(rd, '.2f')}), 5 h section {_fmt(xsec)} "
               f"(orders {_fmt(rx, '.2f')})")


# ---------------------------------------------------------------------------- 3. analytic

def _axial_scene(D=40.0, t=5.0):
    L = 345.0
    return Scene(flow=NO_FLOW, diffusion=Diffusion(D, 0.0, D, 0.0),
                 initial=_AxialMode(L), duration=t,
                 observe=Observe(diagram_every=None, snapshots=(t,)))


@dataclass(frozen=True)
class _AxialMode:
    """phi0 = 1/2 + 1/2 cos(pi x / L)."""

    L: float

    def __call__(self, r, x):
        return 0.5 + 0.5 * np.cos(np.pi * x / self.L) + 0.0 * r


def analytic_axial(ctx: Context, method: str) -> Row:
    """Axial cosine mode under diffusion alone: exp(-D (pi/L)^2 t) decay, second order."""
    scene = _axial_scene()
    D, L, t = 40.0, 345.0, scene.duration
    errors = []
    for nx in ctx.settings.axial_levels:
        grid = Grid(nx, 1, 1)
        res = ctx.mol(scene, grid, integrator="expm") if method == "mol" else ctx.fd(scene, grid)
        exact = 0.5 + 0.5 * np.cos(np.pi * res.x / L) * np.exp(-D * (np.pi / L) ** 2 * t)
        errors.append(float(np.max(np.abs(res.final - exact[None, :]))))
    h = [L / nx for nx in ctx.settings.axial_levels]
    ctx.figures.setdefault("convergence", {})[f"axial cosine, {method}"] = (h, errors, 2)
    return _order_row(f"analytic-axial[{method}]", errors, 2, 0.15, "",
                      f"max error at 5 h, nx={list(ctx.settings.axial_levels)}:")


def bessel_wavenumber(r_i: float, r_s: float) -> float:
    """Smallest k > 0 (1/mm) with J1(k r_i) Y1(k r_s) = J1(k r_s) Y1(k r_i): the first
    no-flux radial eigenmode of the annulus."""
    f = lambda k: special.j1(k * r_i) * special.y1(k * r_s) - special.j1(k * r_s) * special.y1(k * r_i)  # noqa: E731
    ks = np.linspace(1e-3, 2 * np.pi / (r_s - r_i), 400)
    vals = f(ks)
    i = int(np.argmax(np.sign(vals[:-1]) != np.sign(vals[1:])))
    return float(optimize.brentq(f, ks[i], ks[i + 1], xtol=1e-14))


@dataclass(frozen=True)
class _RadialMode:
    """phi0 = 1/2 + a [J0(k r) Y1(k r_i) - Y0(k r) J1(k r_i)], scaled to amplitude 0.4."""

    k: float
    r_i: float

    def shape(self, r):
        k, ri = self.k, self.r_i
        raw = special.j0(k * r) * special.y1(k * ri) - special.y0(k * r) * special.j1(k * ri)
        at_wall = special.j0(k * ri) * special.y1(k * ri) - special.y0(k * ri) * special.j1(k * ri)
        return 0.4 * raw / abs(at_wall)

    def __call__(self, r, x):
        return 0.5 + self.shape(r) + 0.0 * x


def analytic_radial(ctx: Context, method: str) -> Row:
    """First radial Bessel mode of the annulus, no-flux walls, radial diffusion in both layers:
    decays as exp(-D k^2 t); second order across the two layers' different spacings."""
    g = Scene.paper().geometry
    k = bessel_wavenumber(g.r_inner, g.r_outer)
    D, t = 30.0, 1.0
    mode = _RadialMode(k, g.r_inner)
    scene = Scene(flow=NO_FLOW, diffusion=Diffusion(0.0, D, 0.0, D), initial=mode, duration=t,
                  observe=Observe(diagram_every=None, snapshots=(t,)))
    errors = []
    for m in ctx.settings.radial_levels:
        grid = Grid(1, 4 * m, 3 * m)
        res = ctx.mol(scene, grid, integrator="expm") if method == "mol" else ctx.fd(scene, grid)
        exact = 0.5 + mode.shape(res.r) * np.exp(-D * k * k * t)
        errors.append(float(np.max(np.abs(res.final[:, 0] - exact))))
    h = [(g.r_boundary - g.r_inner) / (4 * m) for m in ctx.settings.radial_levels]
    ctx.figures.setdefault("convergence", {})[f"radial Bessel, {method}"] = (h, errors, 2)
    return _order_row(f"analytic-radial[{method}]", errors, 2, 0.15,
                      f"; k = {k:.6f} /mm", f"max error at 1 h, Grid(1, 4m, 3m), "
                      f"m={list(ctx.settings.radial_levels)}:")


# ---------------------------------------------------------------------------- 4. manufactured

MMS_AMPLITUDE = 0.25
MMS_PERIOD_H = 1.0
MMS_DURATION_H = 1.0


def mms_scene() -> Scene:
    """The flow, diffusion (both layers, harmonic rule) of the manufactured solution."""
    return Scene(flow=SurfaceFlow(A=(20.0, 6.0, 3.0, 1.5), B=(4.0, 1.0)),
                 diffusion=Diffusion(30.0, 30.0, 5.0, 5.0), duration=MMS_DURATION_H)


def mms_shape(r, x, geometry):
    """g(r) c(x) and its derivatives for phi_m = 1/2 + a(t) A g(r) c(x).

    g = cos(pi s_i) in the inner layer and -cos(pi s_s) in the surface layer (s the
    position across the layer): continuous, with g' = 0 at r_i, r_b and r_s, so the
    diffusive flux vanishes on the walls and is continuous (zero) across r_b.
    c = cos(pi x/L) + cos(2 pi x/L)/2, c' = 0 at both end walls.
    """
    ri, rb, rs, L = geometry.r_inner, geometry.r_boundary, geometry.r_outer, geometry.length
    surface = r > rb
    H = np.where(surface, rs - rb, rb - ri)
    s = np.where(surface, (r - rb), (r - ri)) / H
    sign = np.where(surface, -1.0, 1.0)
    k = np.pi / H
    g = sign * np.cos(np.pi * s)
    g1 = -sign * k * np.sin(np.pi * s)
    g2 = -sign * k * k * np.cos(np.pi * s)
    q = np.pi / L
    c = np.cos(q * x) + 0.5 * np.cos(2 * q * x)
    c1 = -q * np.sin(q * x) - q * np.sin(2 * q * x)
    c2 = -q * q * np.cos(q * x) - 2 * q * q * np.cos(2 * q * x)
    return g, g1, g2, c, c1, c2


def mms_cell_averages(mesh, scene, nq: int = 4):
    """Cell averages (r-weighted Gauss-Legendre, nq^2 points) of F1 = g c and
    F2 = v . grad(g c) - div(D grad(g c)) (1/h), shapes (n_r, n_x).

    With phi_m = 1/2 + A a(t) F1, the source of Eq. (1) is S = A (a' F1 + a F2); the
    finite-volume equation of the cell averages is then dphi/dt = rhs(phi) + cell average of S.
    """
    z, w = np.polynomial.legendre.leggauss(nq)
    rf, xf = mesh.r_faces, mesh.x_faces
    rq = 0.5 * (rf[:-1, None] + rf[1:, None]) + 0.5 * np.diff(rf)[:, None] * z[None, :]
    xq = 0.5 * (xf[:-1, None] + xf[1:, None]) + 0.5 * np.diff(xf)[:, None] * z[None, :]
    wr = (w[None, :] * rq)                        # r dr weights (up to a constant per cell)
    R = rq[:, :, None, None]
    X = xq[None, None, :, :]
    g, g1, g2, c, c1, c2 = mms_shape(R, X, scene.geometry)
    v = scene.velocity
    d = scene.diffusion
    surface = R > scene.geometry.r_boundary
    Dx = np.where(surface, d.surface_axial, d.inner_axial)
    Dr = np.where(surface, d.surface_radial, d.inner_radial)
    vx, vr = v.vx(R, X), v.vr(R, X)
    F1 = g * c
    F2 = vx * g * c1 + vr * g1 * c - Dx * g * c2 - Dr * (g2 + g1 / R) * c
    W = wr[:, :, None, None] * np.broadcast_to(w, (mesh.n_x, nq))[None, None, :, :]

    def average(F):
        F = np.broadcast_to(F, W.shape)
        return np.sum(W * F, axis=(1, 3)) / np.sum(W, axis=(1, 3))

    return average(F1), average(F2)


def _mms_error(scene, grid, scheme):
    mesh = grid.build(scene.geometry)
    op = assemble(mesh, scene, scheme)
    F1, F2 = (mesh.flatten(f) for f in mms_cell_averages(mesh, scene))
    om = 2 * np.pi / MMS_PERIOD_H

    def a(t):
        return 1.0 + 0.5 * np.sin(om * t)

    def da(t):
        return 0.5 * om * np.cos(om * t)

    out = np.empty(mesh.n)

    def fun(t, y):
        op.rhs(y, out)
        return out + MMS_AMPLITUDE * (da(t) * F1 + a(t) * F2)

    y0 = 0.5 + MMS_AMPLITUDE * a(0.0) * F1
    T = MMS_DURATION_H
    sol = integrate.solve_ivp(fun, (0.0, T), y0, method="BDF", jac=op.A, rtol=1e-9,
                              atol=1e-12, t_eval=[T])
    if not sol.success:
        raise RuntimeError(f"MMS integration failed: {sol.message}")
    exact = 0.5 + MMS_AMPLITUDE * a(T) * F1
    vol = op.volumes
    return float(np.sqrt(np.sum(vol * (sol.y[:, -1] - exact) ** 2)
                         / np.sum(vol * (exact - 0.5) ** 2)))


def manufactured(ctx: Context, scheme: str) -> Row:
    """Manufactured phi_m through the full operator (advection + diffusion, both layers):
    observed order against the scheme's declared ``order``."""
    scene = mms_scene()
    levels = ctx.settings.mms_levels
    errors = [_mms_error(scene, Grid(12 * m, 4 * m, 2 * m), scheme) for m in levels]
    order = SCHEMES[scheme].order
    h = [345.0 / (12 * m) for m in levels]
    ctx.figures.setdefault("convergence", {})[f"MMS, {scheme}"] = (h, errors, order)
    return _order_row(f"mms[{scheme}]", errors, order, 0.2, "",
                      f"rel. L2 error at 1 h, Grid(12m, 4m, 2m), m={list(levels)}:")


# ---------------------------------------------------------------------------- 5. symmetry, bounds

SYMMETRY_BOUND = 1e-8


def _symmetric_scene():
    return Scene(flow=SurfaceFlow(A=(20.0, 6.0, 3.0, 1.5), B=(0.0,)), duration=2.0)


def symmetry(ctx: Context, method: str) -> Row:
    """B = 0 and symmetric pulses: the solution is its own mirror image about L/2."""
    scene = _symmetric_scene()
    grid = ctx.settings.symmetry_grid
    if method == "baseline":
        res = ctx.fd(scene, grid)
    else:
        # symmetry=False: the whole drum, not the half-domain solve mirrored (which would
        # make this check vacuous).
        res = ctx.mol(scene, grid, method, rtol=1e-8, atol=1e-11, symmetry=False)
    err = max(float(np.max(np.abs(res.diagram - res.diagram[:, ::-1]))),
              float(np.max(np.abs(res.final - res.final[:, ::-1]))))
    return Row(f"symmetry[{method}]", err, f"<= {SYMMETRY_BOUND:g}", err <= SYMMETRY_BOUND,
               f"max |phi(x) - phi(L - x)| over the 2 h diagram and section, {grid}"
               + ("" if method == "baseline" else ", whole drum, rtol 1e-8"))


BOUND_TOL = 1e-6


def _tophat_scene():
    return Scene(initial=Pulses(edge=0.0))


def boundedness(ctx: Context, method: str) -> Row:
    """Sharp top-hat pulses over 5 h: a bounded scheme stays in [0, 1] (to the integrator's
    tolerance); an unbounded one's overshoot is reported."""
    grid = ctx.settings.bounded_grid
    scene = _tophat_scene()
    if method == "baseline":
        res, bounded, tol = ctx.fd(scene, grid), True, 1e-12
    else:
        res, bounded, tol = ctx.mol(scene, grid, method), SCHEMES[method].bounded, BOUND_TOL
    lo, hi = res.phi_range if hasattr(res, "phi_range") else (res.diagram.min(), res.diagram.max())
    over = max(0.0, -lo, hi - 1.0)
    ctx.figures.setdefault("bounds", {})[method] = (lo, hi)
    detail = f"phi in [{lo:.3g}, {hi:.4g}] for top-hat pulses over 5 h, {grid}"
    if bounded:
        return Row(f"boundedness[{method}]", over, f"<= {tol:g}", over <= tol, detail)
    return Row(f"boundedness[{method}]", over, "info (unbounded scheme)", True, detail)


# ---------------------------------------------------------------------------- 6. the paper

def paper_vortices(ctx: Context) -> Row:
    """psi: one counter-clockwise vortex in the left half, one clockwise in the right half."""
    scene = Scene.paper()
    g = scene.geometry
    x = np.linspace(0, g.length, 691)
    r = np.linspace(g.r_inner, g.r_outer, 201)
    psi = scene.velocity.psi(r[:, None], x[None, :])
    inner = psi[1:-1, 1:-1]
    xi = x[1:-1]
    left, right = inner[:, xi < g.length / 2], inner[:, xi > g.length / 2]
    # Circulation (mm^2/h) around each half, counter-clockwise (x right, r up).
    circ = [_circulation(scene, 0.0, g.length / 2), _circulation(scene, g.length / 2, g.length)]
    ccw_left = float(np.mean(left > 0))
    cw_right = float(np.mean(right < 0))
    value = min(circ[0], -circ[1])
    ctx.figures["psi"] = (x, r, psi)
    return Row("paper-vortices", value, "> 0 and one sign of psi per half",
               bool(value > 0 and ccw_left == 1.0 and cw_right == 1.0),
               f"circulation left {circ[0]:+.4g}, right {circ[1]:+.4g} mm^2/h; psi > 0 on "
               f"{ccw_left:.0%} of the left half, < 0 on {cw_right:.0%} of the right half")


def _circulation(scene, x0, x1, n=2001):
    g = scene.geometry
    v = scene.velocity
    x = np.linspace(x0, x1, n)
    r = np.linspace(g.r_inner, g.r_outer, n)
    trap = integrate.trapezoid
    bottom = trap(v.vx(np.full_like(x, g.r_inner), x), x)
    top = trap(v.vx(np.full_like(x, g.r_outer), x), x)
    right = trap(v.vr(r, np.full_like(r, x1)), r)
    left = trap(v.vr(r, np.full_like(r, x0)), r)
    return float(bottom + right - top - left)


def paper_inner_spacing(ctx: Context) -> Row:
    """The seven pulses of the inner layer at 5 h are narrower-spaced than initially."""
    scene = Scene.paper()
    grid = ctx.settings.paper_grid
    res = ctx.mol(scene, grid)
    mesh = grid.build(scene.geometry)
    inner = ~mesh.is_surface
    row = (res.final[inner] * mesh.area_x[inner, None]).sum(0) / mesh.area_x[inner].sum()
    peaks, _ = find_peaks(row, prominence=0.02)
    initial = scene.geometry.length / (scene.initial.count + 1)
    spacing = float(np.mean(np.diff(res.x[peaks]))) if peaks.size > 1 else float("nan")
    ratio = spacing / initial
    ctx.figures["inner_peaks"] = (res.x, row, res.x[peaks])
    return Row("paper-inner-spacing", ratio, "< 1 with 7 pulses",
               bool(peaks.size == scene.initial.count and ratio < 1),
               f"{peaks.size} pulses in the inner-layer depth average at 5 h, at "
               f"{_fmt(res.x[peaks], '.0f')} mm; mean spacing {spacing:.1f} mm vs "
               f"{initial:.1f} initially ({grid}, upwind)")


def _gauss(x, a, c, var):
    return a * np.exp(-(x - c) ** 2 / (2 * var))


def fit_pulses(x, row, centres, half_window):
    """Gaussian fit a exp(-(x - c)^2 / (2 var)) of each pulse of a diagram row.

    Returns
    -------
    ndarray, shape (n_pulses, 3)
        (a, c mm, var mm^2) per pulse, fitted on |x - guess| < half_window.
    """
    out = []
    for c0 in centres:
        w = np.abs(x - c0) < half_window
        p, _ = curve_fit(_gauss, x[w], row[w], p0=(max(row[w].max(), 1e-6), c0, 10.0),
                         maxfev=5000)
        out.append(p)
    return np.array(out)


def paper_surface_outward(ctx: Context) -> Row:
    """Surface pulse centres (Gaussian fits of the diagram) move towards the nearer end wall."""
    scene = Scene.paper()
    res = ctx.mol(scene, ctx.settings.paper_grid)
    L = scene.geometry.length
    centres = scene.initial.centres_mm(L)
    t_track = 0.25
    track = np.array(centres, float)
    rows = np.where(res.diagram_times <= t_track + 1e-12)[0]
    for i in rows[1:]:
        track = fit_pulses(res.x, res.diagram[i], track, L / 16)[:, 1]
    moved = track - centres
    off = np.abs(centres - L / 2) > 1.0
    outward = moved[off] * np.sign(centres[off] - L / 2)
    value = float(outward.min())
    return Row("paper-surface-outward", value, "> 0 mm for every off-centre pulse",
               bool(value > 0),
               f"displacement of the surface pulse centres over {t_track} h: "
               f"{_fmt(moved, '+.1f')} mm (centre pulse {moved[~off][0]:+.2f} mm)")


def _from_below_scene(centres):
    scene = Scene.paper()
    pulses = Pulses(count=len(centres), centres=tuple(centres))
    return scene.replace(initial=_InnerOnly(pulses, scene.geometry.r_boundary,
                                            scene.geometry.length))


@dataclass(frozen=True)
class _InnerOnly:
    """The pulses' inner-layer part only: by linearity, the tracer that starts below."""

    pulses: Pulses
    r_b: float
    L: float

    def __call__(self, r, x):
        return self.pulses.profile(x, self.L) * (r < self.r_b)


def paper_upwelling(ctx: Context) -> Row:
    """Tracer starting in the inner layer reaches the surface where v_r(r_b) > 0: near the centre."""
    base = Scene.paper()
    L, rb = base.geometry.length, base.geometry.r_boundary
    scene = _from_below_scene(base.initial.centres_mm(L))
    res = ctx.mol(scene, ctx.settings.paper_grid)
    up = base.velocity.vr(np.full_like(res.x, rb * (1 - 1e-12)), res.x) > 0
    peak = res.diagram.max(axis=1)
    first = int(np.argmax(peak > 0.01))
    row = res.diagram[first]
    frac = float(row[up].sum() / row.sum())
    zone = res.x[up]
    return Row("paper-upwelling", frac, ">= 0.8", bool(peak[first] > 0.01 and frac >= 0.8),
               f"the tracer that starts below first shows at the surface at "
               f"t = {res.diagram_times[first] * 60:.1f} min, {frac:.0%} of it in the "
               f"upwelling zone x = {zone.min():.0f}-{zone.max():.0f} mm (v_r(r_b) > 0); "
               f"surface peak {peak.max():.3f} over 5 h")


def paper_blurred(ctx: Context) -> Row:
    """Blurred trajectories: tracer exuding from below moves towards the centre on the surface."""
    base = Scene.paper()
    L = base.geometry.length
    centres = base.initial.centres_mm(L)
    scene = _from_below_scene(centres[np.abs(centres - L / 2) > 1.0])
    res = ctx.mol(scene, ctx.settings.paper_grid)
    x, D, t = res.x, res.diagram, res.diagram_times
    i1, i5 = int(np.argmin(np.abs(t - 1.0))), len(t) - 1
    moves = []
    for half in (x < L / 2, x > L / 2):
        a = x[half][D[i1, half].argmax()]
        b = x[half][D[i5, half].argmax()]
        moves.append(abs(a - L / 2) - abs(b - L / 2))
    ctx.figures["from_below"] = (x, t, D)
    value = float(min(moves))
    return Row("paper-blurred-trajectories", value, "> 0 mm towards the centre",
               bool(value > 0),
               f"surface maximum of tracer from off-centre inner pulses moves {moves[0]:.1f} "
               f"(left) and {moves[1]:.1f} mm (right) towards the centre from 1 h to 5 h; "
               f"peak {D.max():.3f} (faint)")


# ---------------------------------------------------------------------------- 7. diffusion read-back

READBACK_WINDOW_H = (3 / 60, 26 / 60)
READBACK_TOL = 0.03


def diffusion_readback(ctx: Context) -> Row:
    """No flow: Gaussian fits of the surface diagram's pulses, slope of variance / 2 = D_x^s."""
    scene = Scene(flow=NO_FLOW, duration=0.5)
    res = ctx.mol(scene, ctx.settings.readback_grid)
    L = scene.geometry.length
    centres = scene.initial.centres_mm(L)
    t0, t1 = READBACK_WINDOW_H
    sel = np.where((res.diagram_times >= t0 - 1e-12) & (res.diagram_times <= t1 + 1e-12))[0]
    var = np.array([fit_pulses(res.x, res.diagram[i], centres, L / 16)[:, 2] for i in sel])
    mean_var = var.mean(axis=1)
    slope, icpt = np.polyfit(res.diagram_times[sel], mean_var, 1)
    D_fit = 0.5 * slope
    D = scene.diffusion.surface_axial
    err = abs(D_fit - D) / D
    ctx.figures["readback"] = (res.diagram_times[sel], var, slope, icpt, D)
    return Row("diffusion-readback", err, f"<= {READBACK_TOL:g}", bool(err <= READBACK_TOL),
               f"D = slope/2 = {D_fit:.2f} mm^2/h from {len(sel)} rows "
               f"{t0 * 60:.0f}-{t1 * 60:.0f} min x 7 pulses, vs D_x^s = {D:g} "
               f"({ctx.settings.readback_grid}, no flow)")


# ---------------------------------------------------------------------------- stress

def stress(ctx: Context, case: str) -> Row:
    """A stability stress case (mol_drum.stress) for every scheme and the baseline."""
    from .. import stress as st

    c = {k.name: k for k in st.stress_cases(quick=ctx.settings.name == "quick")}[case]
    schemes = ["upwind", "vanleer"] if case == "largest-grid" and ctx.settings.name == "full" \
        else list(SCHEMES)
    runs = [st.run_case(c, s) for s in schemes]
    if c.run_baseline:
        runs.append(st.run_baseline_case(c))
    parts = []
    for r in runs:
        if r["error"]:
            parts.append(f"{r['method']}: {r['error']}")
        else:
            parts.append(f"{r['method']} phi [{r['phi_min']:.3g}, {r['phi_max']:.3g}] "
                         f"drift {r['drift']:.2g} {r['steps']} steps {r['wall_s']:.2f} s")
    mol = [r for r in runs if r["method"] != "baseline" and not r["error"]]
    value = max((r["drift"] for r in mol), default=float("nan"))
    return Row(f"stress[{case}]", value,
               f"MOL drift <= {st.DRIFT_BOUND:g}, bounded to {st.BOUND_SLACK:g} atol",
               all(r["passed"] for r in runs),
               f"{c.what}; n = {c.grid.n}: " + "; ".join(parts))
