"""Magic Formula parameter identification by GA-RLS (seed 000 section 2.2, eqs 17-20).

``vehsim tyre fit DATA --out FIT.tir`` fits the four groups of :mod:`.fit_groups` in sequence --
pure Fx, pure Fy, then the combined-slip weights Gxa and Gyk with the pure parameters fixed --
to measured forces (:mod:`.fit_data`), starting from a ``.tir`` file whose other parameters
(geometry, vertical, moments, ...) are copied into the result.

Cost (eq 17): the squared force error summed over all loads j and samples i of the group's
rows (pure Fx: alpha ~ 0; pure Fy: kappa ~ 0; combined: both slips present), divided by
``n (0.01 F_peak)^2`` (n rows, F_peak the largest |force| of those rows):
``J = (RMS / 1 % of peak)^2``. The scaling leaves the optimum of eq 17 where it is and puts
the fitness of eq 20, ``f = 1 / (1 + J)``, where it selects: 1/2 at 1 % RMS, 1/101 at 10 %.

Stage 1, GA (eqs 19, 20): pymoo's real-coded GA -- individuals are the group's parameter
vectors (eq 19) inside the bounds of eq 18, simulated binary crossover (SBX) and polynomial
mutation (pymoo's operators), and roulette-wheel (fitness-proportional) selection on eq 20's
fitness: pymoo has tournament and random selection only, so :class:`RouletteSelection` is
written here. pymoo's survival keeps the best of parents and children (elitist), so the
roulette's mild pressure does not lose the best individual. The initial population is random
(uniform in the bounds) plus the start file's vector, so the GA never ends worse than the start.

Stage 2, refinement: bounded nonlinear least squares (scipy ``least_squares``, trust-region
reflective) on the same residuals, from the GA optimum and its two runners-up (they may sit in
other valleys; the best end point is kept). The seed allows recursive least squares
on the linearised model or quadratic programming; TRF is the bounded Gauss-Newton iteration
(the same linearisation, re-linearised each step, with a trust region) and stops at a point
satisfying the first-order (KKT) conditions of the bounded problem, which RLS does not
guarantee with bounds active.

The model is the plant's (``magic_formula.steady_state``, MFeval-matched), evaluated over the
rows by its compiled row loop: ~1.7 us a row, so a GA generation of 40 individuals over 1000
rows costs ~70 ms. Deterministic for a given ``seed``.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from vehsim.config import param
from vehsim.errors import ConfigError

from .fit_data import ForceData
from .fit_groups import GROUP_NAMES, GROUPS, Group, bounds
from .magic_formula import INDEX, N_OUT, OUT_FX, OUT_FY, VALID_USE_MODES, _evaluate_rows

#: The keys a group's data cannot identify at a single load (their dfz / load-shape terms).
LOAD_TERMS = frozenset({"PDX2", "PEX2", "PKX2", "PKX3", "PDY2", "PEY2", "PKY2", "PKY4", "PKY7", "PHY2",
                        "PVY2", "PVY4", "REX2", "REY2", "RHY2", "RVY2"})
NOISE_FLOOR = 1e-9  # a group's rows whose peak |force| is below this [N] have no signal


@dataclass(frozen=True)
class FitOptions:
    """Options of :func:`fit_parameters` (the CLI's ``--generations`` etc.)."""

    generations: int = param(60, lo=1, hi=100000, doc="GA generations per group")
    population: int = param(40, lo=4, hi=100000, doc="GA population size")
    seed: int = param(0, lo=0, hi=2 ** 32 - 1, doc="GA random seed")
    groups: tuple[str, ...] = param(GROUP_NAMES, choices=GROUP_NAMES, min_items=1,
                                    doc="groups to fit (fitted in the order of GROUPS)")
    use_mode: int = param(111, doc="MFeval useMode the data was produced with")
    alpha_tol: float = param(0.005, unit="rad", lo=0.0, hi=0.1, doc="|alpha| of a pure longitudinal row")
    kappa_tol: float = param(0.005, unit="-", lo=0.0, hi=0.1, doc="|kappa| of a pure lateral row")
    sbx_eta: float = param(15.0, lo=0.0, doc="SBX distribution index")
    sbx_prob: float = param(0.9, lo=0.0, hi=1.0, doc="crossover probability")
    pm_eta: float = param(20.0, lo=0.0, doc="polynomial mutation distribution index")
    ls_max_nfev: int = param(8, lo=1, doc="least-squares iterations per parameter (each costs p + 1 "
                             "model evaluations)")
    max_rows: int = param(1500, lo=10, doc="rows per group at most (more: evenly thinned, e.g. a 1 kHz run)")
    refine_starts: int = param(3, lo=1, doc="GA individuals (best first) the refinement starts from")
    progress: bool = param(False, doc="a progress bar per group on stderr")


@dataclass(frozen=True)
class GroupFit:
    """The result of one group: its free keys with start, fitted values and bounds (eq 18),
    the frozen keys with the reason, and the RMS error [N] on the group's rows."""

    group: Group
    keys: tuple[str, ...]
    start: np.ndarray
    fitted: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    frozen: dict[str, str]
    n_rows: int
    peak: float
    rms_start: float
    rms_ga: float
    rms: float
    seconds: float
    ga_evaluations: int
    ls_evaluations: int

    @property
    def at_bound(self) -> np.ndarray:
        span = self.hi - self.lo
        return (self.fitted <= self.lo + 1e-6 * span) | (self.fitted >= self.hi - 1e-6 * span)


@dataclass(frozen=True)
class FitResult:
    p_start: np.ndarray
    p_fit: np.ndarray
    groups: tuple[GroupFit, ...]
    options: FitOptions
    values: dict[str, float] = field(default_factory=dict)   # every key written to the .tir


# --------------------------------------------------------------------------
# Rows, model and residuals (eq 17)
# --------------------------------------------------------------------------
def group_rows(data: ForceData, group: Group, opts: FitOptions) -> np.ndarray:
    """Boolean mask of the rows a group is fitted on (pure: the other slip ~ 0)."""
    pure_x = np.abs(data["alpha"]) <= opts.alpha_tol
    pure_y = np.abs(data["kappa"]) <= opts.kappa_tol
    return {"pure_x": pure_x, "pure_y": pure_y, "combined": ~pure_x & ~pure_y}[group.rows]


def thinned(mask: np.ndarray, limit: int) -> np.ndarray:
    """``mask`` keeping at most ``limit`` of its rows, evenly spaced (deterministic): the samples
    of a run are strongly correlated, and the cost grows with the rows."""
    (idx,) = np.nonzero(mask)
    if len(idx) <= limit:
        return mask
    out = np.zeros_like(mask)
    out[idx[np.linspace(0, len(idx) - 1, limit).round().astype(int)]] = True
    return out


def model_inputs(data: ForceData, p: np.ndarray) -> np.ndarray:
    """Rows of (Fz kappa alpha gamma phit Vx P omega) for the compiled model. omega is given
    (Vx / R0, any finite value: it changes no force) so the Re iteration is skipped."""
    vx = data["Vx"]
    omega = np.where(vx != 0.0, vx, 1.0) / p[INDEX["UNLOADED_RADIUS"]]
    z = np.zeros(len(vx))
    return np.ascontiguousarray(np.stack([data["Fz"], data["kappa"], data["alpha"], data["gamma"],
                                          z, vx, data["P"], omega], axis=1))


class GroupModel:
    """The force of one group's rows as a function of its free parameters (eq 17)."""

    def __init__(self, p: np.ndarray, keys, data: ForceData, force: str, use_mode: int):
        self.p = p.copy()
        self.idx = np.array([INDEX[k] for k in keys], dtype=np.int64)
        self.inputs = model_inputs(data, p)
        self.measured = data[force]
        self.col = OUT_FX if force == "Fx" else OUT_FY
        self.use_mode = use_mode
        self.out = np.empty((len(self.measured), N_OUT))
        self.peak = float(np.max(np.abs(self.measured)))
        self.scale = 0.01 * max(self.peak, NOISE_FLOOR) * np.sqrt(len(self.measured))
        self.calls = 0

    def force(self, x: np.ndarray) -> np.ndarray:
        self.p[self.idx] = x
        _evaluate_rows(self.p, self.inputs, 1.0, 1.0, self.use_mode, self.out)
        self.calls += 1
        return self.out[:, self.col].copy()

    def residuals(self, x: np.ndarray) -> np.ndarray:
        """(model - measured) / (0.01 F_peak sqrt(n)): sum of squares = J of eq 17 scaled."""
        r = (self.force(x) - self.measured) / self.scale
        return np.where(np.isfinite(r), r, 1e3)   # a parameter set the model cannot evaluate

    def cost(self, x: np.ndarray) -> float:
        r = self.residuals(x)
        return float(r @ r)

    def rms(self, x: np.ndarray) -> float:
        return float(np.sqrt(self.cost(x)) * 0.01 * max(self.peak, NOISE_FLOOR))


# --------------------------------------------------------------------------
# GA (eqs 19, 20) with pymoo, then the bounded least-squares refinement
# --------------------------------------------------------------------------
def _roulette_selection():
    from pymoo.core.selection import Selection

    class RouletteSelection(Selection):
        """Fitness-proportional (roulette-wheel) selection on eq 20's f = 1 / (1 + J)."""

        def _do(self, problem, pop, n_select, n_parents, *args, random_state=None, **kwargs):
            rng = random_state if random_state is not None else np.random
            f = 1.0 / (1.0 + pop.get("F")[:, 0])                        # eq 20
            f = np.where(np.isfinite(f), f, 0.0)
            prob = f / f.sum() if f.sum() > 0.0 else np.full(len(f), 1.0 / len(f))
            return rng.choice(len(pop), size=(n_select, n_parents), p=prob)

    return RouletteSelection()


def run_ga(model: GroupModel, x0, lo, hi, opts: FitOptions, label: str) -> tuple[np.ndarray, int]:
    """The GA's final population, best first (rows: parameter vectors), and its number of
    cost evaluations."""
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.core.problem import Problem
    from pymoo.operators.crossover.sbx import SBX
    from pymoo.operators.mutation.pm import PM
    from pymoo.optimize import minimize

    class _Cost(Problem):
        def _evaluate(self, X, out, *args, **kwargs):
            out["F"] = np.array([model.cost(x) for x in X])

    rng = np.random.default_rng(opts.seed)
    initial = lo + (hi - lo) * rng.random((opts.population, len(x0)))
    initial[0] = x0
    algorithm = GA(pop_size=opts.population, sampling=initial, selection=_roulette_selection(),
                   crossover=SBX(prob=opts.sbx_prob, eta=opts.sbx_eta),
                   mutation=PM(eta=opts.pm_eta), eliminate_duplicates=True)
    bar = None
    if opts.progress:
        from tqdm import tqdm
        bar = tqdm(total=opts.generations, desc=f"GA {label}", file=sys.stderr, leave=False)

    def progress(alg):
        if bar is not None:
            bar.update(1)
            bar.set_postfix_str(f"RMS {np.sqrt(alg.opt.get('F')[0, 0]):.2f} % of peak")

    calls = model.calls
    res = minimize(_Cost(n_var=len(x0), n_obj=1, xl=lo, xu=hi), algorithm, ("n_gen", opts.generations),
                   seed=opts.seed, verbose=False, callback=progress)
    if bar is not None:
        bar.close()
    X, F = res.pop.get("X"), res.pop.get("F")[:, 0]
    return np.asarray(X[np.argsort(F)], dtype=np.float64), model.calls - calls


def refine(model: GroupModel, starts, lo, hi, opts: FitOptions) -> tuple[np.ndarray, int]:
    """Bounded least squares (trust-region reflective) from the GA's best individuals
    (``opts.refine_starts`` of them: the GA's best and its runners-up may sit in different
    valleys); the best end point, or the GA's best if no refinement improves it."""
    from scipy.optimize import least_squares

    calls = model.calls
    best, best_cost = starts[0], model.cost(starts[0])
    for x in starts[:opts.refine_starts]:
        res = least_squares(model.residuals, np.clip(x, lo, hi), bounds=(lo, hi), method="trf",
                            x_scale="jac", max_nfev=opts.ls_max_nfev * len(x))
        cost = model.cost(res.x)
        if cost < best_cost:
            best, best_cost = res.x, cost
    return best, model.calls - calls


def fit_group(p: np.ndarray, group: Group, data: ForceData, opts: FitOptions, fittyp: int) -> GroupFit:
    """Fit one group on its rows of ``data`` with the other parameters at ``p``."""
    t0 = time.perf_counter()
    rows = data.subset(thinned(group_rows(data, group, opts), opts.max_rows))
    where = {"pure_x": f"|alpha| <= {opts.alpha_tol:g} rad", "pure_y": f"|kappa| <= {opts.kappa_tol:g}",
             "combined": f"|alpha| > {opts.alpha_tol:g} rad and |kappa| > {opts.kappa_tol:g}"}[group.rows]
    if len(rows) < 2 * len(group.keys):
        raise ConfigError(data.source, f"rows for group {group.name} ({group.title})", len(rows),
                          f"at least {2 * len(group.keys)} rows with {where}")
    frozen: dict[str, str] = {}
    single_camber = np.ptp(rows["gamma"]) < 1e-4
    single_load = np.ptp(rows["Fz"]) < 0.05 * p[INDEX["FNOMIN"]]
    for key in group.keys_for(fittyp):
        if key in group.camber and single_camber:
            frozen[key] = f"one camber in the data ({rows['gamma'][0]:.4g} rad): not identifiable"
        elif key in LOAD_TERMS and single_load:
            frozen[key] = "one load in the data: not identifiable"
    keys = tuple(k for k in group.keys_for(fittyp) if k not in frozen)
    start = np.array([p[INDEX[k]] for k in keys])
    lo, hi = (np.array(b) for b in zip(*(bounds(k, v) for k, v in zip(keys, start))))
    model = GroupModel(p, keys, data=rows, force=group.force, use_mode=opts.use_mode)
    if model.peak < NOISE_FLOOR:
        raise ConfigError(data.source, f"{group.force} of group {group.name}", model.peak,
                          f"some nonzero force on the rows with {where}")
    population, n_ga = run_ga(model, start, lo, hi, opts, group.name)
    x_ga = population[0]
    x, n_ls = refine(model, population, lo, hi, opts)
    return GroupFit(group=group, keys=keys, start=start, fitted=x, lo=lo, hi=hi, frozen=frozen,
                    n_rows=len(rows), peak=model.peak, rms_start=model.rms(start), rms_ga=model.rms(x_ga),
                    rms=model.rms(x), seconds=time.perf_counter() - t0, ga_evaluations=n_ga,
                    ls_evaluations=n_ls)


def data_conditions(p: np.ndarray, data: ForceData) -> dict[str, float]:
    """The file values the data fixes besides the fitted groups: the validity ranges widened to
    cover the data (the model limits its inputs to them with useMode 1xx: a fit must not be
    clipped; 10 % margin), and INFLPRES = the data's pressure where it has one (e.g. the ``P``
    column of ``vehsim tyre eval``), so that the file at its own pressure reproduces the data;
    the pressure terms (PPX*, PPY*) keep the start's values and NOMPRES its meaning."""
    out = {}
    for lo_key, hi_key, col in (("FZMIN", "FZMAX", "Fz"), ("KPUMIN", "KPUMAX", "kappa"),
                                ("ALPMIN", "ALPMAX", "alpha"), ("CAMMIN", "CAMMAX", "gamma"),
                                ("PRESMIN", "PRESMAX", "P")):
        values = data[col][np.isfinite(data[col])]
        if len(values) == 0:
            continue
        lo, hi = float(np.min(values)), float(np.max(values))
        if lo < p[INDEX[lo_key]]:
            out[lo_key] = lo * 0.9 if col in ("Fz", "P") else lo - 0.1 * abs(lo)
        if hi > p[INDEX[hi_key]]:
            out[hi_key] = hi * 1.1 if hi > 0 else hi * 0.9
    pressure = data["P"][np.isfinite(data["P"]) & (data["P"] > 0.0)]
    if len(pressure) == len(data) and np.ptp(pressure) < 1.0:
        out["INFLPRES"] = float(pressure[0])
    return out


def fit_parameters(p_start: np.ndarray, data: ForceData, opts: FitOptions) -> FitResult:
    """Fit ``opts.groups`` in the order of :data:`GROUPS` (pure before combined, each with the
    groups before it fixed). Returns the fitted vector and the figures per group."""
    p = p_start.copy()
    values = data_conditions(p, data)
    for key, v in values.items():
        p[INDEX[key]] = v
    fittyp = int(p[INDEX["FITTYP"]])
    fits = []
    for group in GROUPS:
        if group.name not in opts.groups:
            continue
        g = fit_group(p, group, data, opts, fittyp)
        for key, v in zip(g.keys, g.fitted):
            p[INDEX[key]] = v
            values[key] = float(v)
        fits.append(g)
    # every group's RMS with the final parameters (a later group leaves earlier rows as they were
    # up to Gxa, Gyk ~ 1 at the pure rows' small other slip)
    final = []
    for g in fits:
        rows = data.subset(thinned(group_rows(data, g.group, opts), opts.max_rows))
        model = GroupModel(p, g.keys, data=rows, force=g.group.force, use_mode=opts.use_mode)
        final.append(replace(g, rms=model.rms(g.fitted)))
    return FitResult(p_start=p_start.copy(), p_fit=p, groups=tuple(final), options=opts, values=values)


DEFAULT_START = "ev_225_55R17"  # a generic MF 6.1 passenger-car tyre (bundled)


def fit_tyre(data_path, out, start=None, options: FitOptions = FitOptions(), report_dir=None,
             plots: bool = True):
    """``vehsim tyre fit``: fit ``data_path`` (CSV or timeseries.parquet) starting from
    ``start`` (a .tir path or bundled name; default :data:`DEFAULT_START`), write the fitted
    ``.tir`` to ``out`` and the report to ``report_dir`` (default ``<out stem>_report`` next to
    ``out``; ``plots=False``: without the PNGs). Returns (FitResult, {name: path written})."""
    from vehsim.paths import resolve_tyre

    from .fit_data import load_force_data
    from .fit_report import write_report
    from .magic_formula import MagicFormulaTyre
    from .tir_write import write_tir

    for name in options.groups:
        if name not in GROUP_NAMES:
            raise ConfigError("vehsim tyre fit", "--groups", name, f"one of {', '.join(GROUP_NAMES)}")
    if options.use_mode not in VALID_USE_MODES:
        raise ConfigError("vehsim tyre fit", "--mode", options.use_mode, f"one of {VALID_USE_MODES} (MFeval useMode)")
    start_path = resolve_tyre(start or DEFAULT_START, "vehsim tyre fit", "--start")
    tyre = MagicFormulaTyre.from_tir(start_path)
    data = load_force_data(data_path, side=tyre.side)
    t0 = time.perf_counter()
    result = fit_parameters(tyre.p, data, options)
    seconds = time.perf_counter() - t0
    out = Path(out)
    fitted = ", ".join(f"{g.group.name} {100 * g.rms / g.peak:.2f} %" for g in result.groups)
    header = (f"vehsim tyre fit: {data.source.name} ({len(data)} rows) from {start_path.name}, seed "
              f"{options.seed}; RMS of peak force {fitted}")
    write_tir(start_path, result.values, out, header=header)
    MagicFormulaTyre.from_tir(out)           # reads back, passes mf_limits
    report_dir = Path(report_dir) if report_dir else out.with_name(out.stem + "_report")
    paths = write_report(result, data, start_path, out, report_dir, seconds, plots)
    return result, {"tir": out, **paths}
