"""Identification that predicts loops it has not seen (issue 16, item 3): a joint fit of several
measured loops, regularized toward the paper's values, with the static stall region of the
NACA 0012 data taking part, and leave-one-loop-out cross-validation.

    scripts/identify --cross-validate [--loop LOOP ...] [--train-loop LOOP ... | --no-extra] \\
                     [--exclude-near DK] [--summary out/identify_cv.json] [--plot out/identify_cv.png] \\
                     [--train-plot out/identify_cv_train.png] [--polar-plot out/identify_cv_polar.png]

Without --loop the shipped McAlister et al. (1982) frames 9217, 9214, 9213 are the loops left out in
turn, and the shipped extra frames (`EXTRA_FRAMES`) are training-only loops: they take part in every
fit and are never left out (--train-loop gives others, --no-extra none: the three-loop protocol).

What is fitted (docs/airfoils.md, section 6, says why):
- the ONERA stall coefficients of dynstall.identify.GROUPS (lift_d1 left out for the modified
  model, where it has no term);
- the static stall region of Appendix I (Laxman & Venkatesan 2007, Eqs. A1-A6) through seven
  parameters `POLAR_PARAMS` (stall angle, lift drop, its rate, post-stall lift slope, moment drop,
  its rate, drag at theta_max), written per evaluation as a table polar (airfoil = table,
  polar_file) at each loop's Mach number, with the attached line (slope p0(M), zero-lift angle 0)
  given to the FMU as polar_lift_slope / polar_zero_lift_angle. No Rust change.

The cost is a maximum a posteriori one:

    sum over loops l and coefficients C of (n_eff / N_lC) sum_i (r_i / s_C)^2
      + sum over parameters p of ((p - p_paper) / sigma_p)^2  (+ the damping limit of identify)

with s_C the error accepted per coefficient (`ERROR_SCALE`), N_lC the loop's points of C and
n_eff (`N_EFF`) the number of independent errors a curve is taken to carry (its residuals are
strongly correlated along the loop, so its N points do not count as N independent ones).
"""

from __future__ import annotations

import hashlib
import json
import math
import pathlib
import sys
import tempfile
import time
from dataclasses import dataclass, field, replace

import numpy as np

from . import identify as ident
from .cli import ArgumentParser, Progress, fail, prog_name
from .paths import DEFAULT_FMU, REPO

PROG = prog_name("dynstall-identify")
DATA_DIR = REPO / "data" / "mcalister1982"
#: The shipped McAlister frames (data/mcalister1982/README.md): frame, M, k; alpha = 15 + 10 sin(k tau).
SHIPPED_FRAMES = (("9217", 0.290, 0.098), ("9214", 0.292, 0.049), ("9213", 0.294, 0.024))
#: The shipped training-only frames (data/mcalister1982/README.md): frame, M, k, mean, amplitude (deg),
#: alpha = mean + amplitude sin(k tau). A repeat of 9217's condition (9208), a faster and a quasi-static
#: loop at 15 deg (9218, 9210), and five reduced frequencies at a mean angle of 10 deg.
EXTRA_FRAMES = (("9208", 0.280, 0.097, 15.0, 9.9), ("9218", 0.283, 0.151, 14.9, 9.9),
                ("9210", 0.295, 0.010, 15.0, 10.0), ("9221", 0.302, 0.010, 9.9, 9.9),
                ("9222", 0.302, 0.024, 9.9, 9.9), ("9223", 0.302, 0.048, 10.0, 9.9),
                ("9302", 0.302, 0.096, 9.8, 9.9), ("9307", 0.302, 0.145, 9.9, 9.9))

#: Mach number at which the prior's static-stall values are Appendix I's (the experiment's nominal
#: M = 0.29).
M_REF = 0.29
#: One fitted static stall region serves every loop within this distance of M_REF (0.275 - 0.305):
#: there Appendix I's own Mach dependence moves the stall angle by at most 0.13 deg (a tenth of its
#: prior sigma), lift_drop by 0.011, lift_drop_rate by 0.009, moment_drop by 0.0014 and
#: moment_drop_rate by 0.006 (each below a tenth of its prior sigma), so the Mach dependence is left
#: to the attached slope p0(M) and Eq. A6's theta_M(M), which follow each loop's Mach number. A loop
#: farther away is refused while the static region is fitted (with --no-static the FMU's own
#: Appendix I follows every loop's Mach number).
MACH_WINDOW = 0.015
#: The strict variant's "same mean angle": mean angles closer than this (deg).
SAME_MEAN_DEG = 1.0

# --------------------------------------------------------------------------- static stall polar

#: The parameters of the static stall region, their units and meaning (Appendix I for theta >= the
#: stall angle theta_d = stall_angle, delta = theta - theta_d):
#:   CL = p0 theta_d + lift_post_slope delta - lift_drop (1 - exp(-lift_drop_rate delta)),
#:   CM = -moment_drop (1 - exp(-moment_drop_rate delta)),
#:   CD = Cd0 - (Cd0 - drag_max)(1 - f^u), f and u as Eq. A6.
#: The stall angle is one angle for all three, as in Appendix I (one separation moves lift, moment
#: and drag). The moment and drag parameters move their own load only (STATIC_LOAD); the stall angle
#: and the lift parameters move all three, because the moment and drag stall equations' coefficients
#: depend on the static Delta Cz (docs/models.md): through them the weights of the CL, CM and CD
#: residuals move the optimum.
POLAR_PARAMS = ("stall_angle", "lift_drop", "lift_drop_rate", "lift_post_slope",
                "moment_drop", "moment_drop_rate", "drag_max")
STATIC_LOAD = {n: (n.split("_", 1)[0] if n.startswith(("moment", "drag")) else None) for n in POLAR_PARAMS}
POLAR_UNITS = {n: ("deg" if n.endswith("stall_angle") else "1/deg" if n.endswith(("rate", "slope")) else "")
               for n in POLAR_PARAMS}
#: Prior 1-sigma of each static parameter: what a NACA 0012 static polar at M 0.3 plausibly differs
#: from Appendix I by (stall angle: a degree and a half, the spread of measured static stall angles
#: at this Mach and Reynolds number; the levels: about a third of their own value).
POLAR_SIGMA = {"stall_angle": 1.5, "lift_drop": 0.2, "lift_drop_rate": 0.15, "lift_post_slope": 0.01,
               "moment_drop": 0.04, "moment_drop_rate": 0.25, "drag_max": 0.1}
POLAR_BOUNDS = {"stall_angle": (10.0, 15.5), "lift_drop": (0.0, 1.5), "lift_drop_rate": (0.02, 2.0),
                "lift_post_slope": (-0.03, 0.05), "moment_drop": (0.0, 0.3), "moment_drop_rate": (0.05, 3.0),
                "drag_max": (0.1, 0.8)}
CD0 = 0.008
THETA_MAX_DEG = 25.0
TABLE_LIMIT_DEG, TABLE_STEP_DEG = 40.0, 0.1

#: Prior 1-sigma of an ONERA coefficient: this fraction of the paper's value (ROLE_SCALE of
#: dynstall.identify where the paper's value is 0).
ONERA_SIGMA_FRACTION = 0.5
#: Error accepted per coefficient, s_C (see the module doc): about 1/30 of each coefficient's range
#: over the McAlister loops (CL ~1.5, CM ~0.3, CD ~0.6), half the 0.1 scatter of CL max between
#: repeated frames (data/mcalister1982/README.md) for CL; CM and CD in proportion.
ERROR_SCALE = {"cl": 0.05, "cm": 0.01, "cd": 0.02}
#: Independent errors per measured curve (a loop's residuals are correlated over about 1/10 cycle).
N_EFF = 10
#: The ONERA models as the figures name them (--model).
MODEL_TITLES = {"modified": "modified ONERA model", "petot": "Petot's ONERA model"}


def lift_slope_per_deg(mach: float) -> float:
    """Appendix I's lift slope p0(M), 1/deg."""
    return 0.10 * (1 - mach**8) / math.sqrt(1 - mach**2)


def appendix_i_stall(mach: float = M_REF) -> dict:
    """The paper's values of POLAR_PARAMS at Mach number `mach` (Appendix I, Eqs. A1-A6)."""
    theta_d = 15 * (1 - mach**2)
    return {"stall_angle": theta_d,
            "lift_drop": 0.7 * (1 - mach),
            "lift_drop_rate": 0.5 - (1.5 - mach) * mach**2,
            "lift_post_slope": 0.1 * mach**4,
            "moment_drop": 0.09 + 0.08 * math.exp(-30 * (mach - 0.6) ** 2),
            "moment_drop_rate": 0.4 + 0.21 * math.atan(22 * (0.45 - mach)),
            "drag_max": 0.30}


def static_polar(alpha_deg, mach: float, p: dict):
    """(cl, cd, cm) arrays of the parameterized Appendix I at angles alpha_deg (deg) and Mach
    number `mach` (p0 and Eq. A6's theta_M follow the Mach number; the stall region follows p);
    odd in alpha for cl and cm, even for cd, Delta Cd held at its theta_max value beyond it."""
    a = np.asarray(alpha_deg, dtype=float)
    theta, sign = np.abs(a), np.where(a < 0, -1.0, 1.0)
    p0 = lift_slope_per_deg(mach)
    td = p["stall_angle"]
    d = np.maximum(theta - td, 0.0)
    dcz = (p0 - p["lift_post_slope"]) * d + p["lift_drop"] * (1 - np.exp(-p["lift_drop_rate"] * d))
    dcm = p["moment_drop"] * (1 - np.exp(-p["moment_drop_rate"] * d))
    theta_mach = 18 - 2 * math.atan(4 * mach)
    u = (THETA_MAX_DEG - td) / (theta_mach - td)
    frac = (THETA_MAX_DEG - np.minimum(np.maximum(theta, td), THETA_MAX_DEG)) / (THETA_MAX_DEG - td)
    dcd = (CD0 - p["drag_max"]) * (1 - frac**u)
    return p0 * a - sign * dcz, CD0 - dcd, -sign * dcm


def write_polar(path, mach: float, p: dict) -> str:
    """The table polar (docs/polars.md) of `static_polar` on -40..40 deg every 0.1 deg."""
    n = int(round(TABLE_LIMIT_DEG / TABLE_STEP_DEG))
    alpha = np.arange(-n, n + 1) * TABLE_STEP_DEG
    cl, cd, cm = static_polar(alpha, mach, p)
    lines = [f"# NACA 0012, Appendix I of Laxman & Venkatesan (2007) at M = {mach:g} with the stall region "
             "fitted by dynstall.identify_cv",
             "# " + ", ".join(f"{k} = {p[k]:.6g}" for k in POLAR_PARAMS), "alpha_deg,cl,cd,cm"]
    lines += [f"{x:.4f},{y:.12g},{z:.12g},{w:.12g}" for x, y, z, w in zip(alpha, cl, cd, cm)]
    pathlib.Path(path).write_text("\n".join(lines) + "\n")
    return str(path)


def static_feasible(p: dict, mach: float) -> str:
    """'' if the static parameters give a usable polar at `mach`, else why not."""
    theta_mach = 18 - 2 * math.atan(4 * mach)
    if not p["stall_angle"] < theta_mach - 0.3:
        return f"stall_angle = {p['stall_angle']:g} deg must stay below Eq. A6's theta_M = {theta_mach:.2f} deg"
    return ""


# --------------------------------------------------------------------------- the parameter set


@dataclass
class Setup:
    """What is fitted, the prior and the weights."""

    onera: list  # ONERA coefficient names fitted
    static: list  # POLAR_PARAMS fitted (the others held at the paper's)
    prior: dict  # name -> paper value
    sigma: dict  # name -> prior 1-sigma (already scaled by prior_scale)
    bounds: dict  # name -> (lo, hi)
    error_scale: dict = field(default_factory=lambda: dict(ERROR_SCALE))
    n_eff: float = N_EFF
    min_damping: float = ident.MIN_DAMPING_RATIO
    model: str = "modified"  # the ONERA model fitted (FmuLoopModel.model): "modified" or "petot"

    @property
    def names(self) -> list:
        return list(self.onera) + list(self.static)


def make_setup(model: ident.FmuLoopModel, coefs_present, static=True, prior_scale=1.0, error_scale=None,
               n_eff=N_EFF) -> Setup:
    onera = [n for load in ("lift", "moment", "drag")
             if load in {ident.LOAD_OF[c] for c in coefs_present} for n in ident.GROUPS[load]
             if not (n == "lift_d1" and model.model == "modified")]
    prior = {n: model.defaults[n] for n in onera}
    prior.update(appendix_i_stall(M_REF))
    sigma = {n: prior_scale * (ONERA_SIGMA_FRACTION * abs(prior[n]) if prior[n] != 0
                               else ident.ROLE_SCALE[ident.role(n)]) for n in onera}
    sigma.update({n: prior_scale * s for n, s in POLAR_SIGMA.items()})
    bounds = {n: ident.ROLE_BOUNDS[ident.role(n)] for n in onera}
    bounds.update(POLAR_BOUNDS)
    return Setup(onera, list(POLAR_PARAMS) if static else [], prior, sigma, bounds,
                 {**ERROR_SCALE, **(error_scale or {})}, n_eff, model=model.model)


class TableRunner:
    """Runs loops through an FmuLoopModel with a set of ONERA coefficients and static parameters:
    the static ones as a table polar per loop Mach number, written once per distinct set into
    `folder` (named by a hash of the set and the Mach number)."""

    def __init__(self, model: ident.FmuLoopModel, folder):
        self.model = model
        self.folder = pathlib.Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self._written: dict = {}

    def polar_file(self, mach: float, static: dict) -> str:
        key = (round(mach, 12),) + tuple(round(static[k], 15) for k in POLAR_PARAMS)
        if key not in self._written:
            why = static_feasible(static, mach)
            if why:
                raise ident.IdentifyError(why)
            name = hashlib.sha1(repr(key).encode()).hexdigest()[:16]
            self._written[key] = write_polar(self.folder / f"polar_M{mach:g}_{name}.csv", mach, static)
        return self._written[key]

    def run(self, loop: ident.Loop, values: dict):
        """The model's last cycle of `loop` (as FmuLoopModel.run) at `values` (ONERA coefficients
        and, if any POLAR_PARAMS are in it, the static stall: all seven must then be given)."""
        coefs = {**self.model.defaults, **{n: v for n, v in values.items() if n in ident.GROUP_OF}}
        if not any(n in values for n in POLAR_PARAMS):
            return self.model.run(loop, coefs)
        static = {n: values[n] for n in POLAR_PARAMS}
        table_loop = replace(loop, airfoil="table", polar_file=self.polar_file(loop.mach, static))
        coefs["polar_lift_slope"] = math.degrees(lift_slope_per_deg(loop.mach))  # 1/rad
        coefs["polar_zero_lift_angle"] = 0.0
        return self.model.run(table_loop, coefs)

    def residuals(self, loops, values: dict, cycles_out=None) -> dict:
        """Model minus measured per (loop, coefficient), each point on its own stroke."""
        res = {}
        for loop in loops:
            cycle = self.run(loop, values)
            if cycles_out is not None:
                cycles_out[loop.name] = cycle
            for c, (alpha_p, value_p) in loop.points.items():
                res[(loop.name, c)] = ident.on_branches(cycle[0], cycle[1][c], loop.upstroke[c], alpha_p) - value_p
        return res


# --------------------------------------------------------------------------- the joint fit


@dataclass
class JointFit:
    loops: list  # names of the loops fitted
    values: dict  # every fitted and held value (ONERA coefficients and static parameters)
    sigma: dict  # Gauss-Newton 1-sigma of each fitted parameter
    rms: dict  # (loop, coefficient) -> RMS at the fit
    curves: dict  # loop -> model cycle at the fit
    cost_data: float
    cost_prior: float
    iterations: int
    nfev: int
    seconds: float
    message: str


def joint_fit(runner: TableRunner, loops, setup: Setup, max_nfev=60, tol=1e-6, log=print,
              progress: Progress | None = None) -> JointFit:
    """The MAP fit of setup.names to `loops` (module doc), from the paper's values, by
    scipy.optimize.least_squares (trust-region reflective, bounds), forward-difference Jacobian
    with one FMU run per column colour (an ONERA coefficient, a moment or a drag static parameter moves
    its own load's rows only, so one of each load shares a run; the stall angle and the static lift
    parameters move all three and have a run each).
    The loops' strokes (upstroke) must be assigned already. Uses `loops` and nothing else."""
    from scipy.optimize import least_squares

    t0 = time.perf_counter()
    names = setup.names
    # The static parameters not fitted are held at the paper's values in the table; when none is fitted
    # they are left out, so that the FMU's own Appendix I (airfoil = naca0012) is used.
    base = {n: v for n, v in setup.prior.items() if setup.static or n not in POLAR_PARAMS}
    x0 = np.array([setup.prior[n] for n in names])
    sig = np.array([setup.sigma[n] for n in names])
    lo = np.array([setup.bounds[n][0] for n in names])
    hi = np.array([setup.bounds[n][1] for n in names])
    x0 = np.clip(x0, lo, hi)
    keys = [(l.name, c) for l in loops for c in l.points]
    npts = {k: len(next(l for l in loops if l.name == k[0]).points[k[1]][0]) for k in keys}
    w_rows = np.concatenate([np.full(npts[k], math.sqrt(setup.n_eff / npts[k]) / setup.error_scale[k[1]])
                             for k in keys])
    row_coef = np.concatenate([np.full(npts[k], k[1]) for k in keys])
    n_data = len(w_rows)
    loads = {ident.LOAD_OF[k[1]] for k in keys}
    damped = [load for load in ("lift", "moment", "drag") if load in loads and setup.min_damping > 0
              and f"{load}_a0" in names]

    def values_at(x):
        return {**base, **dict(zip(names, map(float, x)))}

    def vector(x, cycles_out=None):
        v = values_at(x)
        res = runner.residuals(loops, v, cycles_out)
        data = np.concatenate([res[k] for k in keys]) * w_rows
        pen = ident.damping_penalty(v, damped, setup.min_damping)[0]
        return np.concatenate([data, (x - x0) / sig, pen])

    state = {"nfev": 0, "iterations": 0}
    cache = {}

    def fun(x):
        key = x.tobytes()
        if key not in cache:
            cache.clear()
            state["nfev"] += 1
            if progress is not None:
                progress.update()
            cache[key] = vector(x)
        return cache[key]

    load_of = {**ident.GROUP_OF, **STATIC_LOAD}
    colours = []
    by_load = {load: [i for i, n in enumerate(names) if load_of[n] == load] for load in ident.GROUPS}
    for j in range(max([len(v) for v in by_load.values()] + [0])):
        colours.append([v[j] for v in by_load.values() if j < len(v)])
    colours += [[i] for i, n in enumerate(names) if load_of[n] is None]  # stall angle, lift: all loads
    coef_of_load = {load: c for c, load in ident.LOAD_OF.items()}
    row_mask = [row_coef == coef_of_load[load_of[n]] if load_of[n] else np.ones(n_data, bool) for n in names]

    def jac(x):
        f0 = fun(x)
        J = np.zeros((len(f0), len(x)))
        for colour in colours:
            xp = x.copy()
            steps = {}
            for i in colour:
                h = 1e-3 * sig[i]
                if xp[i] + h > hi[i]:
                    h = -h
                xp[i] += h
                steps[i] = h
            fp = vector(xp)
            for i, h in steps.items():
                J[:n_data, i][row_mask[i]] = (fp[:n_data] - f0[:n_data])[row_mask[i]] / h
        J[n_data:n_data + len(x), :] = np.diag(1.0 / sig)
        for r, grad in enumerate(ident.damping_penalty(values_at(x), damped, setup.min_damping)[1]):
            for i, n in enumerate(names):
                J[n_data + len(x) + r, i] = grad.get(n, 0.0)
        state["iterations"] += 1
        r = f0[:n_data] / w_rows
        parts = ", ".join(f"{c.upper()} {math.sqrt(np.mean(r[row_coef == c] ** 2)):.4f}"
                          for c in ident.COEFFICIENTS if np.any(row_coef == c))
        if progress is not None:
            progress.note(f"{'+'.join(l.name for l in loops)}: iteration {state['iterations']}, RMS {parts}")
        log(f"  [{'+'.join(l.name for l in loops)}] iteration {state['iterations']:3d}: cost "
            f"{float(f0 @ f0):.4e}, RMS {parts}")
        return J

    sol = least_squares(fun, x0, jac=jac, bounds=(lo, hi), x_scale=sig, method="trf", max_nfev=max_nfev,
                        xtol=tol, ftol=tol, gtol=tol)
    cycles = {}
    f = vector(sol.x, cycles)
    values = values_at(sol.x)
    res = runner.residuals(loops, values)
    rms = ident.rms_of(res)
    cost_data = float(f[:n_data] @ f[:n_data])
    cost_prior = float(f[n_data:n_data + len(names)] @ f[n_data:n_data + len(names)])
    # Gauss-Newton covariance of the MAP estimate, (J^T J)^-1 of the whole normalized vector (data,
    # prior, damping rows), scaled by the data's misfit chi^2 / (number of independent errors - p)
    # when that exceeds 1: the residuals are model error more than noise, and this lets them say so.
    J = sol.jac
    n_independent = setup.n_eff * len(keys)
    s2 = max(1.0, cost_data / max(n_independent - len(names), 1))
    cov = s2 * np.linalg.pinv(J.T @ J)
    sigma = {n: float(math.sqrt(max(cov[i, i], 0.0))) for i, n in enumerate(names)}
    return JointFit([l.name for l in loops], values, sigma, rms, cycles, cost_data, cost_prior,
                    state["iterations"], state["nfev"], time.perf_counter() - t0, sol.message)


# --------------------------------------------------------------------------- cross-validation


@dataclass
class CrossValidation:
    loops: list  # names of the loops left out in turn, in order
    defaults: dict  # (loop, coefficient) -> RMS, paper's defaults (airfoil = naca0012); training loops too
    fitted: dict  # (loop, coefficient) -> RMS, the fit of all loops; training loops too
    predicted: dict  # (loop, coefficient) -> RMS, the fit without that loop (left-out loops only)
    fit_all: JointFit
    folds: dict  # left-out loop -> JointFit of the others
    curves: dict  # (loop, "defaults" | "fitted" | "predicted") -> model cycle
    setup: Setup
    train: list = field(default_factory=list)  # names of the training-only loops
    exclude_near_k: float = 0.0  # the strict variant's Delta k (0: every training loop in every fold)

    def goal(self) -> dict:
        """Issue 16's goal: every left-out loop better than the defaults in each coefficient, and
        the mean CL RMS over left-out loops <= 0.12."""
        worse = [f"{l} {c}" for (l, c), v in self.predicted.items() if not v < self.defaults[(l, c)]]
        cl = [v for (l, c), v in self.predicted.items() if c == "cl"]
        mean_cl = float(np.mean(cl)) if cl else float("nan")
        return {"every_left_out_loop_better": not worse, "not_better": worse, "mean_cl_rms_left_out": mean_cl,
                "mean_cl_goal": 0.12, "mean_cl_reached": bool(mean_cl <= 0.12)}


def assign_strokes(model: ident.FmuLoopModel, loops, branches="auto", log=print) -> dict:
    """Each loop's strokes from the paper's model on that loop alone (its own data, nothing fitted);
    returns the paper's cycles and RMS per (loop, coefficient)."""
    cycles, rms = {}, {}
    for loop in loops:
        cycle = model.run(loop, model.defaults)
        ident.assign_branches(loop, cycle, branches, log)
        cycles[loop.name] = cycle
        for c, (alpha_p, value_p) in loop.points.items():
            r = ident.on_branches(cycle[0], cycle[1][c], loop.upstroke[c], alpha_p) - value_p
            rms[(loop.name, c)] = float(np.sqrt(np.mean(r**2)))
    return {"cycles": cycles, "rms": rms}


def predict(runner: TableRunner, loop: ident.Loop, values: dict):
    """RMS per coefficient of `values` on `loop`, and the cycle."""
    cycles = {}
    res = runner.residuals([loop], values, cycles)
    return ident.rms_of(res), cycles[loop.name]


def near(loop: ident.Loop, out: ident.Loop, exclude_near_k: float) -> bool:
    """The strict variant's rule: `loop` is a measurement too close to the left-out `out` to be in
    its fold: reduced frequencies closer than exclude_near_k at the same mean angle (SAME_MEAN_DEG)."""
    return abs(loop.k - out.k) < exclude_near_k and abs(loop.mean_deg - out.mean_deg) < SAME_MEAN_DEG


def fold_loops(loops, train, i: int, exclude_near_k: float = 0.0) -> list:
    """The loops fold i is fitted to: every loop but the i-th, and the training-only loops, less
    those near the i-th (`near`; none when exclude_near_k is 0)."""
    out = loops[i]
    return ([l for j, l in enumerate(loops) if j != i]
            + [t for t in train if not near(t, out, exclude_near_k)])


def cross_validate(runner: TableRunner, loops, setup: Setup, fit=joint_fit, branches="auto", log=print,
                   progress: Progress | None = None, train=(), exclude_near_k: float = 0.0,
                   **fit_options) -> CrossValidation:
    """Leave-one-loop-out over `loops`: the paper's defaults on each loop; the joint fit of all loops
    and the training-only loops `train`; and for each of `loops` the joint fit of the others and of
    `train` (less the training loops near it, with exclude_near_k > 0: `fold_loops`), which then
    predicts it. `fit` is called with exactly those loops and never sees the left-out one."""
    loops, train = list(loops), list(train)
    if len(loops) < 2:
        raise ident.IdentifyError(f"cross-validation needs at least 2 loops, not {len(loops)}")
    if len({l.name for l in loops + train}) != len(loops) + len(train):
        raise ident.IdentifyError("two loops (left-out or training) have the same name")
    base = assign_strokes(runner.model, loops + train, branches, log)
    curves = {(n, "defaults"): c for n, c in base["cycles"].items()}
    log(f"fit of all {len(loops)} loops" + (f" and {len(train)} training-only loops" if train else ""))
    fit_all = fit(runner, loops + train, setup, log=log, progress=progress, **fit_options)
    for n, c in fit_all.curves.items():
        curves[(n, "fitted")] = c
    folds, predicted = {}, {}
    for i, out in enumerate(loops):
        others = fold_loops(loops, train, i, exclude_near_k)
        dropped = [t.name for t in train if t not in others]
        log(f"fold {i + 1}/{len(loops)}: fit without {out.name}"
            + (f" (and without the training loops near it: {', '.join(dropped)})" if dropped else ""))
        fold = fit(runner, others, setup, log=log, progress=progress, **fit_options)
        folds[out.name] = fold
        rms, cycle = predict(runner, out, fold.values)
        predicted.update(rms)
        curves[(out.name, "predicted")] = cycle
    return CrossValidation([l.name for l in loops], base["rms"], dict(fit_all.rms), predicted, fit_all, folds,
                           curves, setup, [t.name for t in train], exclude_near_k)


# --------------------------------------------------------------------------- report


def summary(cv: CrossValidation) -> dict:
    names = cv.setup.names
    folds = cv.folds
    params = {}
    for n in names:
        fold_values = {k: f.values[n] for k, f in folds.items()}
        params[n] = {"paper": cv.setup.prior[n], "prior_sigma": cv.setup.sigma[n], "fitted": cv.fit_all.values[n],
                     "sigma_gauss_newton": cv.fit_all.sigma[n], "folds": fold_values,
                     "fold_spread": float(np.std(list(fold_values.values()))) if fold_values else None,
                     "unit": POLAR_UNITS.get(n, "")}
    per_loop, per_train = {}, {}
    for name in cv.loops + cv.train:
        tables = (("defaults", cv.defaults), ("fitted", cv.fitted)) + \
            ((("predicted", cv.predicted),) if name in cv.loops else ())
        (per_loop if name in cv.loops else per_train)[name] = {
            what: {c: table[(name, c)] for (l, c) in table if l == name} for what, table in tables}
    return {"loops": per_loop, "training_loops": per_train, "goal": cv.goal(), "parameters": params,
            "settings": {"model": cv.setup.model, "error_scale": cv.setup.error_scale, "n_eff": cv.setup.n_eff,
                         "min_damping": cv.setup.min_damping, "static_fitted": cv.setup.static,
                         "prior_reference_mach": M_REF, "exclude_near_k": cv.exclude_near_k,
                         "same_mean_deg": SAME_MEAN_DEG},
            "fits": {"all": fit_info(cv.fit_all), **{f"without {k}": fit_info(f) for k, f in folds.items()}}}


def fit_info(f: JointFit) -> dict:
    return {"loops": f.loops, "cost_data": f.cost_data, "cost_prior": f.cost_prior, "iterations": f.iterations,
            "nfev": f.nfev, "seconds": f.seconds, "message": f.message}


def print_table(cv: CrossValidation, log=print):
    log(f"\n{'loop':<8} {'coef':<4} {'defaults':>9} {'fitted':>9} {'predicted':>10}")
    for name in cv.loops:
        for c in ident.COEFFICIENTS:
            if (name, c) in cv.defaults:
                d, f, p = cv.defaults[(name, c)], cv.fitted[(name, c)], cv.predicted[(name, c)]
                log(f"{name:<8} {c:<4} {d:>9.4f} {f:>9.4f} {p:>10.4f}{'' if p < d else '  (not better)'}")
    if cv.train:
        log("training-only loops (in every fold's fit, never left out):")
        for name in cv.train:
            for c in ident.COEFFICIENTS:
                if (name, c) in cv.defaults:
                    log(f"{name:<8} {c:<4} {cv.defaults[(name, c)]:>9.4f} {cv.fitted[(name, c)]:>9.4f} {'-':>10}")
    g = cv.goal()
    log(f"mean CL RMS over left-out loops: {g['mean_cl_rms_left_out']:.4f} (goal <= 0.12: "
        f"{'reached' if g['mean_cl_reached'] else 'not reached'}); every left-out loop better than the "
        f"defaults in every coefficient: {'yes' if g['every_left_out_loop_better'] else 'no: ' + ', '.join(g['not_better'])}")
    log(f"\n{'parameter':<18} {'paper':>9} {'prior 1s':>9} {'fitted':>9} {'GN 1s':>8} {'fold spread':>11}")
    s = summary(cv)["parameters"]
    for n, p in s.items():
        log(f"{n:<18} {p['paper']:>9.4g} {p['prior_sigma']:>9.3g} {p['fitted']:>9.4g} "
            f"{p['sigma_gauss_newton']:>8.2g} {p['fold_spread']:>11.2g}")


def plot_loops(cv: CrossValidation, loops, path: str, train=()):
    """The left-out loops (defaults, fitted, predicted); with `train` the training-only loops instead
    (defaults and the fit of all loops)."""
    if train:
        rows = [(loop, f", {loop.mean_deg:g} + {loop.amplitude_deg:g} sin",
                 [("paper defaults", "--", cv.curves[(loop.name, "defaults")], cv.defaults),
                  ("fitted (all loops)", "-", cv.curves[(loop.name, "fitted")], cv.fitted)])
                for loop in train]
        title = f"Training-only loops (McAlister et al. 1982, {MODEL_TITLES[cv.setup.model]})"
    else:
        rows = [(loop, "", [("paper defaults", "--", cv.curves[(loop.name, "defaults")], cv.defaults),
                            ("fitted with it (all loops)", "-", cv.curves[(loop.name, "fitted")], cv.fitted),
                            ("predicted without it", "-.", cv.curves[(loop.name, "predicted")], cv.predicted)])
                for loop in loops]
        title = f"Leave-one-loop-out cross-validation (McAlister et al. 1982, {MODEL_TITLES[cv.setup.model]})"
    ident.plot_rows(rows, path, title if rows else "")


def plot_polars(cv: CrossValidation, path: str):
    """The static curves: Appendix I vs the fit of all loops vs each fold's."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    a = np.linspace(0, 30, 601)
    sets = [("Appendix I (paper)", "--", appendix_i_stall(M_REF)),
            ("fitted, all loops", "-", {n: cv.fit_all.values[n] for n in POLAR_PARAMS})]
    sets += [(f"fitted without {k}", ":", {n: f.values[n] for n in POLAR_PARAMS}) for k, f in cv.folds.items()]
    fig, axes = plt.subplots(1, 3, figsize=(13.5, 3.6))
    for label, style, p in sets:
        cl, cd, cm = static_polar(a, M_REF, p)
        for ax, y in zip(axes, (cl, cm, cd)):
            ax.plot(a, y, style, lw=1.4, label=label)
    for ax, name in zip(axes, ("CL", "CM", "CD")):
        ax.set_xlabel("alpha (deg)")
        ax.set_ylabel(f"static {name}")
        ax.grid(alpha=0.3)
    axes[0].legend(fontsize=7)
    fig.suptitle(f"Static NACA 0012 polar at M = {M_REF:g}: the stall region the loops constrain "
                 f"({MODEL_TITLES[cv.setup.model]})")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


# --------------------------------------------------------------------------- command line


def shipped_loop_specs(coefs=ident.COEFFICIENTS, frames=SHIPPED_FRAMES) -> list:
    """--loop specs of shipped frames: (frame, M, k) at 15 + 10 sin, or (frame, M, k, mean, amplitude)."""
    return [",".join(f"data={DATA_DIR / f'frame{f[0]}_{c}.csv'}" for c in coefs)
            + f",name={f[0]},mach={f[1]},k={f[2]},mean={f[3] if len(f) > 3 else 15:g},"
              f"amplitude={f[4] if len(f) > 3 else 10:g},motion=sin" for f in frames]


def build_parser():
    ap = ArgumentParser(
        prog=PROG,
        description="Leave-one-loop-out cross-validation of a joint, regularized fit of the ONERA stall "
                    "coefficients and the static stall region (docs/airfoils.md, section 6).",
        epilog="""Without --loop: the shipped McAlister et al. (1982) frames 9217, 9214, 9213 with CL, CM, CD are
left out in turn, and the shipped frames 9208, 9218, 9210, 9221, 9222, 9223, 9302, 9307 are
training-only loops (in every fit, never left out; --no-extra: none, the three-loop protocol). With
--loop, the training-only loops are the --train-loop ones only. --exclude-near DK (the strict
variant): a fold also leaves out the training loops within Delta k < DK of its left-out loop at the
same mean angle (within 1 deg). While the static stall region is fitted, every loop's Mach number
must be within 0.015 of 0.29 (one fitted static set; docs/airfoils.md, section 6).
Loop keys as for scripts/identify (data=, mach, k, mean, amplitude, motion, semichord, name); the
static stall region is Appendix I's NACA 0012, so airfoil must be naca0012 while it is fitted.

Progress: one step per residual evaluation (every loop of a fit run once); the total shown is
(loops + 1) x --max-nfev, an upper bound. Exit status: 0 done (whether or not the goal is met),
1 the fit failed, 2 a bad argument (named on stderr).
""")
    ap.add_argument("--cross-validate", action="store_true", required=True,
                    help="run the leave-one-loop-out cross-validation (this mode)")
    ap.add_argument("--loop", action="append", default=[], metavar="LOOP",
                    help="a measured loop, left out in turn; repeatable (>= 2)")
    ap.add_argument("--train-loop", action="append", default=[], metavar="LOOP",
                    help="a training-only loop: in every fold's fit, never left out; repeatable")
    ap.add_argument("--no-extra", action="store_true",
                    help="no training-only loops (the shipped three-loop protocol)")
    ap.add_argument("--exclude-near", type=float, default=0.0, metavar="DK",
                    help="strict variant: a fold leaves out the training loops with |k - k_out| < DK at the "
                         "left-out loop's mean angle (>= 0; 0 none)")
    ap.add_argument("--coefficients", default="cl,cm,cd", help="measured coefficients used")
    ap.add_argument("--no-static", action="store_true", help="fit the ONERA coefficients only (Appendix I as it is)")
    ap.add_argument("--prior-scale", type=float, default=1.0,
                    help="multiplies every prior 1-sigma, 1 (> 0; large = weak regularization)")
    ap.add_argument("--weights", default=",".join(f"{c}={v:g}" for c, v in ERROR_SCALE.items()),
                    help="error accepted per coefficient s_C (residuals are divided by it)")
    ap.add_argument("--n-eff", type=float, default=N_EFF, help="independent errors per measured curve, 1 (> 0)")
    ap.add_argument("--model", choices=("modified", "petot"), default="modified", help="ONERA model")
    ap.add_argument("--branches", choices=("auto", "forward", "reverse", "nearest"), default="auto",
                    help="how measured points are assigned to the up- or down-stroke")
    ap.add_argument("--cycles", type=int, default=4, help="cycles simulated from rest, 1 (>= 2)")
    ap.add_argument("--steps-per-cycle", type=int, default=240, help="communication steps per cycle, 1 (> 0)")
    ap.add_argument("--speed-of-sound", type=float, default=330.0, help="m/s (> 0)")
    ap.add_argument("--max-nfev", type=int, default=60, help="most residual evaluations per fit, 1 (>= 1)")
    ap.add_argument("--fmu", default=str(DEFAULT_FMU), help="the DynamicStall FMU")
    ap.add_argument("--out-dir", default="out/identify_cv",
                    help="folder of the fitted polar tables and the start values of the fit of all loops")
    ap.add_argument("--summary", default="out/identify_cv.json", help="summary JSON written here")
    ap.add_argument("--plot", default="out/identify_cv.png", help="loops PNG written here; '' for none")
    ap.add_argument("--train-plot", default="out/identify_cv_train.png",
                    help="training-only loops PNG written here (when there are any); '' for none")
    ap.add_argument("--polar-plot", default="out/identify_cv_polar.png", help="static polars PNG; '' for none")
    return ap


def check_arguments(ap, args):
    ap.check_positive("--prior-scale", args.prior_scale)
    ap.check_positive("--n-eff", args.n_eff)
    ap.check_at_least("--cycles", args.cycles, 2, "the last cycle is compared with the one before")
    ap.check_at_least("--steps-per-cycle", args.steps_per_cycle, 1)
    ap.check_positive("--speed-of-sound", args.speed_of_sound, "m/s")
    ap.check_at_least("--max-nfev", args.max_nfev, 1)
    ap.check_positive("--exclude-near", args.exclude_near, allow_zero=True)
    if args.no_extra and args.train_loop:
        ap.bad("--no-extra", "given with --train-loop: drop one of them")
    keep = [c.strip().lower() for c in args.coefficients.split(",") if c.strip()]
    if not keep or any(c not in ident.COEFFICIENTS for c in keep):
        ap.bad("--coefficients", f"{args.coefficients!r}: a comma-separated list of cl, cm, cd")
    weights = {}
    for item in filter(None, (s.strip() for s in args.weights.split(","))):
        c, _, v = item.partition("=")
        try:
            weights[c.strip().lower()] = float(v)
        except ValueError:
            ap.bad("--weights", f"{item!r}: expected cl=NUMBER (cm=, cd=)")
        if c.strip().lower() not in ident.COEFFICIENTS or not (math.isfinite(weights[c.strip().lower()])
                                                                and weights[c.strip().lower()] > 0):
            ap.bad("--weights", f"{item!r}: expected cl=, cm= or cd= a number > 0")
    specs = args.loop or shipped_loop_specs()
    train_specs = args.train_loop or ([] if args.loop or args.no_extra else shipped_loop_specs(frames=EXTRA_FRAMES))
    parsed = {}
    for option, given in (("--loop", specs), ("--train-loop", train_specs)):
        try:
            parsed[option] = [ident.parse_loop(s, {"semichord": 0.2}) for s in given]
        except ident.IdentifyError as e:
            ap.bad(option, str(e).removeprefix("--loop").lstrip(": "))
    loops, train = parsed["--loop"], parsed["--train-loop"]
    if len(loops) < 2:
        ap.bad("--loop", f"{len(loops)} loop given: cross-validation needs at least 2")
    names = [l.name for l in loops + train]
    if len(set(names)) != len(names):
        ap.bad("--train-loop" if len({l.name for l in loops}) == len(loops) else "--loop",
               f"two loops have the same name {sorted(n for n in set(names) if names.count(n) > 1)[0]!r} (give name=)")
    for option, group in (("--loop", loops), ("--train-loop", train)):
        for l in group:
            l.points = {c: v for c, v in l.points.items() if c in keep}
            if not l.points:
                ap.bad("--coefficients", f"loop {l.name}: none of {args.coefficients} measured")
            if not args.no_static and l.airfoil != "naca0012":
                ap.bad(option, f"loop {l.name}: airfoil = {l.airfoil}; the fitted static stall region is the "
                               "NACA 0012 of Appendix I (give --no-static for another airfoil)")
            if not args.no_static and abs(l.mach - M_REF) > MACH_WINDOW + 1e-12:
                ap.bad(option, f"loop {l.name}: mach = {l.mach:g} is more than {MACH_WINDOW:g} from {M_REF:g}, "
                               "where the one fitted static stall region applies (give --no-static)")
    ap.check_output("--out-dir", args.out_dir, folder=True)
    for option in ("--summary", "--plot", "--train-plot", "--polar-plot"):
        ap.check_output(option, getattr(args, option[2:].replace("-", "_")))
    ap.arguments_checked()
    if not pathlib.Path(args.fmu).is_file():
        ap.bad("--fmu", f"{args.fmu}: no FMU there (build it with scripts/build-fmu)")
    return loops, train, weights


def main(argv=None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    loops, train, weights = check_arguments(ap, args)
    out_dir = pathlib.Path(args.out_dir)
    try:
        def log(text):  # every fit writes its own table: the FMU's note on reading each one is noise
            if "FMU ok: polar_file" not in text:
                print(text)

        with ident.FmuLoopModel(args.fmu, args.model, args.steps_per_cycle, args.cycles,
                                args.speed_of_sound, log=log) as model:
            out_dir.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryDirectory(prefix="identify_cv_") as tmp:
                runner = TableRunner(model, tmp)
                present = sorted({c for l in loops + train for c in l.points}, key=ident.COEFFICIENTS.index)
                setup = make_setup(model, present, not args.no_static, args.prior_scale, weights, args.n_eff)
                with Progress((len(loops) + 1) * args.max_nfev, "cross-validate", "evaluations") as progress:
                    cv = cross_validate(runner, loops, setup, branches=args.branches, progress=progress,
                                        train=train, exclude_near_k=args.exclude_near, max_nfev=args.max_nfev)
                print_table(cv)
                start = {n: v for n, v in cv.fit_all.values.items() if n in ident.GROUP_OF}
                start["model"] = ident.ENUMS["model"][args.model]
                if setup.static:
                    static = {n: cv.fit_all.values[n] for n in POLAR_PARAMS}
                    for mach in sorted({l.mach for l in loops + train}):
                        path = write_polar(out_dir / f"polar_fitted_M{mach:g}.csv", mach, static)
                        print(f"fitted static polar at M = {mach:g}: {path}")
                    mach = loops[0].mach
                    start.update({"airfoil": ident.ENUMS["airfoil"]["table"],
                                  "polar_file": str((out_dir / f"polar_fitted_M{mach:g}.csv").resolve()),
                                  "polar_lift_slope": math.degrees(lift_slope_per_deg(mach)),
                                  "polar_zero_lift_angle": 0.0})
                (out_dir / "fitted_start_values.json").write_text(json.dumps(start, indent=2) + "\n")
                print(f"start values of the fit of all loops (fmpy.simulate_fmu): {out_dir / 'fitted_start_values.json'}")
            if args.summary:
                pathlib.Path(args.summary).parent.mkdir(parents=True, exist_ok=True)
                pathlib.Path(args.summary).write_text(json.dumps(summary(cv), indent=2) + "\n")
                print(f"summary: {args.summary}")
            if args.plot:
                pathlib.Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
                plot_loops(cv, loops, args.plot)
                print(f"plot: {args.plot}")
            if args.train_plot and train:
                pathlib.Path(args.train_plot).parent.mkdir(parents=True, exist_ok=True)
                plot_loops(cv, loops, args.train_plot, train)
                print(f"training loops plot: {args.train_plot}")
            if args.polar_plot and setup.static:
                pathlib.Path(args.polar_plot).parent.mkdir(parents=True, exist_ok=True)
                plot_polars(cv, args.polar_plot)
                print(f"polar plot: {args.polar_plot}")
    except ident.IdentifyError as e:
        return fail(ap.prog, str(e))
    return 0


if __name__ == "__main__":
    sys.exit(main())
