"""Identifies the ONERA stall coefficients of the DynamicStall FMU from measured hysteresis loops
of a pitching airfoil, by bounded nonlinear least squares (scipy.optimize.least_squares) driving
the FMU itself through fmpy.

    scripts/identify --loop "data=frame9217_cl.csv,mach=0.29,k=0.098,mean=15,amplitude=10,motion=sin" \
                     [--loop ...] [--fit lift] [--json fitted.json] [--plot fitted.png]

Each loop is a pitching motion alpha = mean + amplitude * sin(k tau) (or cos), tau = V t / b, at
Mach M (V = M * speed_of_sound), with measured points (alpha_deg and any of cl, cm, cd). The model
is run for a few cycles from rest and its last cycle is compared with the points, each point
with the model's loop on the same branch (up-stroke or down-stroke, see `assign_branches`).
Prints the fitted values with 1-sigma uncertainties from the Jacobian at the solution, writes them
as a JSON of start values for fmpy.simulate_fmu(start_values=...), and plots measured vs paper
defaults vs fitted. docs/airfoils.md is the user's guide. Console script: dynstall-identify.
"""

from __future__ import annotations

import json
import math
import os
import pathlib
import sys
import time
from ctypes import c_double, c_uint
from dataclasses import dataclass, field

import numpy as np

from .cli import ArgumentParser, Progress, fail, prog_name
from .fmu import PAPER_START, Fmu
from .paths import DEFAULT_FMU

PROG = prog_name("dynstall-identify")

# The ONERA stall coefficients, by the load they act on (modelDescription.xml; Section III.A of
# Laxman & Venkatesan 2007). Lift coefficients change CL only, moment ones CM only, drag ones CD
# only (the stall equations of Eqs. 3, 5, 7 are uncoupled and their coefficients depend on the
# static dCz, not on each other's states): `FmuLoopModel.jacobian` uses that to perturb one
# coefficient of each load in the same FMU run.
GROUPS = {
    "lift": ["lift_d1", "lift_a0", "lift_a1", "lift_r0", "lift_r1", "lift_e1"],
    "moment": ["moment_sigma1", "moment_a0", "moment_a1", "moment_r0", "moment_r1", "moment_e1"],
    "drag": ["drag_sigma0", "drag_sigma1", "drag_a0", "drag_a1", "drag_r0", "drag_r1", "drag_e1"],
}
COEFFICIENTS = ("cl", "cm", "cd")
LOAD_OF = {"cl": "lift", "cm": "moment", "cd": "drag"}
OUTPUT_OF = {"cl": "CL", "cm": "CM", "cd": "CD"}
GROUP_OF = {name: load for load, names in GROUPS.items() for name in names}

# Default bounds, by the coefficient's role. The FMU itself refuses a0 <= 0, a1 < 0, r0 <= 0,
# r1 < 0 (every stall equation must stay damped, docs/models.md section 10); the other bounds
# only keep the search in a physically plausible box, several times the paper's values.
ROLE_BOUNDS = {
    "d1": (-1.0, 1.0), "sigma0": (-0.05, 0.05), "sigma1": (-1.0, 1.0),
    "a0": (0.005, 5.0), "a1": (0.0, 10.0), "r0": (0.005, 3.0), "r1": (0.0, 10.0), "e1": (-2.0, 2.0),
}
# Typical magnitudes (for steps and scaling) where the paper's value is 0.
ROLE_SCALE = {"d1": 0.04, "sigma0": 0.003, "sigma1": 0.04, "a0": 0.3, "a1": 0.2, "r0": 0.2, "r1": 0.2, "e1": 0.05}

# --branches auto takes the points in reverse file order only when that fits the start model
# with an RMS below this fraction of the forward order's.
AUTO_REVERSE_RATIO = 0.7

# Smallest damping ratio a0 / (2 r0) of each stall equation at dCz = 0 (the paper's values:
# 0.75 lift, 0.625 moment and drag), kept by a penalty (see `identify`).
MIN_DAMPING_RATIO = 0.5

ENUMS = {
    "model": {"quasi_steady": 1, "petot": 2, "modified": 3},
    "airfoil": {"naca0012": 1, "naca23010": 2, "table": 3},
}


def role(name: str) -> str:
    return name.split("_", 1)[1]


class IdentifyError(Exception):
    """A problem with the inputs; the message says which and why."""


# --------------------------------------------------------------------------- measured loops


@dataclass
class Loop:
    """One measured loop and its conditions."""

    name: str
    mach: float
    k: float  # reduced frequency omega b / V
    mean_deg: float
    amplitude_deg: float
    motion: str = "sin"  # alpha = mean + amplitude * sin(k tau), or cos
    semichord: float = 0.2  # m
    airfoil: str = "naca0012"
    polar_file: str = ""
    # measured points per coefficient: (alpha_deg, value), in the order digitized
    points: dict = field(default_factory=dict)
    # per coefficient: True where the point is on the up-stroke (set by assign_branches)
    upstroke: dict = field(default_factory=dict)

    def describe(self) -> str:
        return (f"{self.name}: M = {self.mach:g}, k = {self.k:g}, alpha = {self.mean_deg:g} + "
                f"{self.amplitude_deg:g} {self.motion}(k tau) deg, b = {self.semichord:g} m, airfoil = "
                f"{self.airfoil}{' (' + self.polar_file + ')' if self.polar_file else ''}; points: "
                + ", ".join(f"{c} {len(self.points[c][0])}" for c in COEFFICIENTS if c in self.points))


def read_points(path: str) -> dict:
    """{coefficient: (alpha_deg, values)} from a CSV with a header `alpha_deg` plus any of cl, cm, cd
    (`#` comments, blank lines ignored)."""
    try:
        lines = pathlib.Path(path).read_text().splitlines()
    except OSError as e:
        raise IdentifyError(f"{path}: cannot be read ({e.strerror})") from None
    header, rows = None, []
    for no, raw in enumerate(lines, 1):
        text = raw.split("#", 1)[0].strip()
        if not text:
            continue
        fields = [f.strip().lower() for f in text.split(",")]
        if header is None:
            if fields[0] != "alpha_deg" or not set(fields[1:]) & set(COEFFICIENTS):
                raise IdentifyError(f"{path}, line {no}: the header must be alpha_deg followed by any of "
                                    f"cl, cm, cd; found `{text}`")
            unknown = [f for f in fields[1:] if f not in COEFFICIENTS]
            if unknown or len(set(fields)) != len(fields):
                raise IdentifyError(f"{path}, line {no}: columns {unknown or fields} are unknown or repeated")
            header = fields
            continue
        if len(fields) != len(header):
            raise IdentifyError(f"{path}, line {no}: {len(fields)} values, the header has {len(header)}")
        try:
            values = [float(f) for f in fields]
        except ValueError:
            raise IdentifyError(f"{path}, line {no}: `{text}` is not all numbers") from None
        if not all(math.isfinite(v) for v in values):
            raise IdentifyError(f"{path}, line {no}: `{text}` has a non-finite value")
        rows.append(values)
    if header is None:
        raise IdentifyError(f"{path}: no header line (alpha_deg, then any of cl, cm, cd)")
    if len(rows) < 5:
        raise IdentifyError(f"{path}: {len(rows)} points; a loop needs at least 5")
    data = np.array(rows)
    return {c: (data[:, 0].copy(), data[:, j].copy()) for j, c in enumerate(header) if j > 0}


LOOP_KEYS = {"data", "name", "mach", "k", "mean", "amplitude", "motion", "semichord", "airfoil", "polar_file"}


def parse_loop(spec: str, defaults: dict) -> Loop:
    """A Loop from `key=value,key=value` (keys LOOP_KEYS; data= may repeat), with `defaults`
    for the keys not given."""
    values, files, given = dict(defaults), [], set()
    for item in filter(None, (s.strip() for s in spec.split(","))):
        if "=" not in item:
            raise IdentifyError(f"--loop {spec!r}: `{item}` is not key=value")
        key, value = (s.strip() for s in item.split("=", 1))
        if key not in LOOP_KEYS:
            raise IdentifyError(f"--loop {spec!r}: unknown key `{key}` (known: {', '.join(sorted(LOOP_KEYS))})")
        if key == "data":
            files.append(value)
        else:
            values[key] = value
            given.add(key)
    if not files:
        raise IdentifyError(f"--loop {spec!r}: no data=FILE")
    for key in ("mach", "k", "mean", "amplitude"):
        if values.get(key) is None:
            raise IdentifyError(f"--loop {spec!r}: `{key}` not given (in the loop or as --{key})")
    numbers = {}
    for key, need, ok in (("mach", "0 < mach < 1", lambda x: 0 < x < 1), ("k", "k > 0", lambda x: x > 0),
                          ("mean", "a finite number", lambda x: True), ("amplitude", "amplitude > 0", lambda x: x > 0),
                          ("semichord", "semichord > 0", lambda x: x > 0)):
        where = "" if key in given else f" (from --{key})"  # the value and where it came from
        try:
            numbers[key] = float(values[key])
        except ValueError:
            raise IdentifyError(f"--loop {spec!r}: {key} = {values[key]!r}{where}: not a number") from None
        if not (math.isfinite(numbers[key]) and ok(numbers[key])):
            raise IdentifyError(f"--loop {spec!r}: {key} = {values[key]}{where}: need {need}")
    mach, k, mean, amp, b = (numbers[x] for x in ("mach", "k", "mean", "amplitude", "semichord"))
    motion = values.get("motion", "sin")
    if motion not in ("sin", "cos"):
        raise IdentifyError(f"--loop {spec!r}: motion must be sin or cos, not {motion!r}")
    airfoil = values.get("airfoil", "naca0012")
    if airfoil not in ENUMS["airfoil"]:
        raise IdentifyError(f"--loop {spec!r}: airfoil must be one of {', '.join(ENUMS['airfoil'])}")
    polar_file = values.get("polar_file") or ""
    if airfoil == "table":
        if not polar_file:
            raise IdentifyError(f"--loop {spec!r}: airfoil=table needs polar_file")
        if os.path.exists(polar_file):  # else: a name inside the FMU's resources/
            polar_file = os.path.abspath(polar_file)
    points = {}
    for f in files:
        for c, v in read_points(f).items():
            if c in points:
                raise IdentifyError(f"--loop {spec!r}: {c} is given by two files")
            points[c] = v
    name = values.get("name") or pathlib.Path(files[0]).stem.split("_")[0]
    return Loop(name, mach, k, mean, amp, motion, b, airfoil, polar_file, points)


# --------------------------------------------------------------------------- the FMU


def zero_start_item(variable):
    """The value that selects the paper's zero initial states for an FMU's `initial_state`
    variable, or None for an FMU without it (built before issue 16): the enumeration item
    `zero` (by name) if the variable has one, else None."""
    if variable is None or variable.declaredType is None:
        return None
    items = [i.name for i in (variable.declaredType.items or [])]
    return "zero" if "zero" in items else None


class FmuLoopModel:
    """Runs pitching loops through one extracted FMU and one FMU2Slave instance, reset with
    fmi2Reset between runs.

    Inputs are given with their exact analytic rates (rates = inputs), N steps per cycle
    (a multiple of 4, so that the turning points are sample points), max_step just above the
    communication step so that every step is one RK4 substep (unless the FMU's stability bound
    asks for more): the outputs are then smooth functions of the coefficients, as the
    finite-difference Jacobian needs."""

    def __init__(self, fmu_path=DEFAULT_FMU, model="modified", steps_per_cycle=240, cycles=4,
                 speed_of_sound=330.0, fixed=None, log=print):
        fmu_path = pathlib.Path(fmu_path)
        if not fmu_path.is_file():
            raise IdentifyError(f"{fmu_path}: no FMU there (build it with scripts/build-fmu)")
        if model not in ENUMS["model"] or model == "quasi_steady":
            raise IdentifyError(f"model = {model!r}: the ONERA coefficients act in petot and modified only")
        self.package = Fmu(fmu_path)  # unzipped once, into a temporary folder
        self.md = self.package.md
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.defaults = {n: float(self.vars[n].start) for names in GROUPS.values() for n in names}
        self.model = model
        self.steps_per_cycle = max(8, int(math.ceil(steps_per_cycle / 4.0)) * 4)
        self.cycles = max(2, int(cycles))
        self.speed_of_sound = float(speed_of_sound)
        self.fixed = dict(fixed or {})
        for n in self.fixed:
            if n not in self.vars:
                raise IdentifyError(f"--set {n}: the FMU has no variable {n}")
        self.log = log
        self.runs = 0
        self.run_seconds = 0.0
        self._shown: set[str] = set()
        self.unzip_dir = str(self.package.unzip_dir)
        self.zero_start = zero_start_item(self.vars.get("initial_state"))
        self._instantiate()

    # -- life cycle
    def _instantiate(self):
        # Not logAll (a message per call): events (e.g. what the FMU derived from a polar file),
        # warnings and errors.
        self.instance = self.package.new(
            name="identify", logging_on=True,
            categories=["logEvents", "logStatusWarning", "logStatusError", "logStatusFatal"])
        self.fmu = self.instance.fmu
        self._fresh = True
        vr = lambda names: (c_uint * len(names))(*[self.vars[n].valueReference for n in names])
        self._in_names = ["pitch", "pitch_rate", "pitch_acceleration"]
        self._vr_in, self._val_in = vr(self._in_names), (c_double * 3)()
        self._vr_out, self._val_out = vr(["CL", "CM", "CD"]), (c_double * 3)()

    @property
    def _messages(self) -> list[tuple[int, str]]:
        return [(s, t) for s, _, t in self.instance.messages]

    def close(self):
        instance, self.instance, self.fmu = getattr(self, "instance", None), None, None
        if instance is not None:
            instance.free()
        self.package.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # -- one run
    def _set(self, name, value):
        self.instance.set(name, value)

    def motion(self, loop: Loop):
        """(t, alpha, alpha_rate, alpha_acceleration) in s and rad, over all cycles, and the step."""
        v = loop.mach * self.speed_of_sound
        omega = loop.k * v / loop.semichord
        n = self.steps_per_cycle * self.cycles
        h = 2 * math.pi / omega / self.steps_per_cycle
        t = h * np.arange(n + 1)
        mean, amp = math.radians(loop.mean_deg), math.radians(loop.amplitude_deg)
        if loop.motion == "sin":
            s, c = np.sin(omega * t), np.cos(omega * t)
            return t, mean + amp * s, amp * omega * c, -amp * omega**2 * s, h, v
        c, s = np.cos(omega * t), np.sin(omega * t)
        return t, mean + amp * c, -amp * omega * s, -amp * omega**2 * c, h, v

    def run(self, loop: Loop, coefficients: dict):
        """The model's last cycle: (alpha_deg[N+1], {cl, cm, cd: [N+1]}) and the largest change of
        CL, CM, CD from the cycle before (a measure of how periodic the response already is)."""
        started = time.perf_counter()
        t, a, ad, add, h, v = self.motion(loop)
        fmu = self.fmu
        if not self._fresh:
            fmu.reset()
        self._fresh = False
        self.instance.clear_messages()
        try:
            fmu.setupExperiment(startTime=0.0)
            params = {"model": self.model, "airfoil": loop.airfoil, "rates": 1, **PAPER_START,
                      "semichord": loop.semichord,
                      "speed_of_sound": self.speed_of_sound, "mach_from_velocity": True,
                      "max_step": 1.01 * h}
            if loop.airfoil == "table":
                params["polar_file"] = loop.polar_file
            # The paper's start from zero states (issue 16 adds `initial_state`, default steady):
            # the loops are compared after several cycles, but runs stay those of the paper.
            if self.zero_start is not None:
                params["initial_state"] = self.zero_start
            params.update(self.fixed)
            params.update(coefficients)
            for name, value in params.items():
                self._set(name, value)
            fmu.enterInitializationMode()
            self._set("velocity", v)
            self._set("velocity_rate", 0.0)
            fmu.exitInitializationMode()
            inputs = np.column_stack([a, ad, add])
            out = np.empty((len(t), 3))
            # The raw ctypes functions (fmpy keeps them in _functions), with the status checked
            # here: fmpy's wrappers cost more than the FMU's step itself.
            raw = getattr(fmu, "_functions", {})
            set_real = raw.get("fmi2SetReal", fmu.fmi2SetReal)
            get_real = raw.get("fmi2GetReal", fmu.fmi2GetReal)
            do_step = raw.get("fmi2DoStep", fmu.fmi2DoStep)
            comp = fmu.component
            vr_in, val_in, vr_out, val_out = self._vr_in, self._val_in, self._vr_out, self._val_out
            for i, (t_i, row) in enumerate(zip(t.tolist(), inputs.tolist())):
                val_in[0], val_in[1], val_in[2] = row
                status = set_real(comp, vr_in, 3, val_in) or get_real(comp, vr_out, 3, val_out)
                out[i] = val_out
                if i + 1 < len(t):
                    status = status or do_step(comp, t_i, h, 1)
                if status and status > 1:
                    raise IdentifyError(f"fmi2 call failed at t = {t_i} s with status {status}")
        except Exception as e:
            errors = [m for s, m in self._messages if s >= 3]
            raise IdentifyError(f"the FMU failed on loop {loop.name} with {coefficients}: "
                                f"{errors[-1] if errors else e}") from None
        finally:
            self._show_messages()
            self.runs += 1
            self.run_seconds += time.perf_counter() - started
        n = self.steps_per_cycle
        last, previous = out[-n - 1:], out[-2 * n - 1:-n]
        change = np.max(np.abs(last - previous), axis=0)
        return (np.degrees(a[-n - 1:]), {c: last[:, j] for j, c in enumerate(COEFFICIENTS)},
                dict(zip(COEFFICIENTS, change)))

    def _show_messages(self):
        for status, text in self._messages:
            key = text[:50]
            if key not in self._shown:
                self._shown.add(key)
                self.log(f"  FMU {['ok', 'warning', 'discard', 'error', 'fatal'][min(status, 4)]}: {text}")


# --------------------------------------------------------------------------- branches


def model_branches(alpha_deg: np.ndarray, values: np.ndarray):
    """The model's loop over one cycle (N+1 samples, first = last) split at its turning points
    into the up-stroke and the down-stroke, each as (alpha increasing, value)."""
    a, y = alpha_deg[:-1], values[:-1]
    n = len(a)
    i_min, i_max = int(np.argmin(a)), int(np.argmax(a))
    up = [(i_min + j) % n for j in range((i_max - i_min) % n + 1)]
    down = [(i_max + j) % n for j in range((i_min - i_max) % n + 1)][::-1]
    return (a[up], y[up]), (a[down], y[down])


def on_branches(alpha_deg, values, up_mask, points_alpha):
    """Model values at the measured angles, each on its point's branch (clamped to the motion's
    angle range)."""
    (au, yu), (ad, yd) = model_branches(alpha_deg, values)
    return np.where(up_mask, np.interp(points_alpha, au, yu), np.interp(points_alpha, ad, yd))


def arcs_by_order(alpha_pts: np.ndarray) -> np.ndarray:
    """True for the points on the arc that runs, in file order, from the smallest angle to the
    largest (cyclically; the largest-angle point belongs to it, the smallest to the other arc)."""
    n = len(alpha_pts)
    i_min, i_max = int(np.argmin(alpha_pts)), int(np.argmax(alpha_pts))
    mask = np.zeros(n, dtype=bool)
    for j in range(1, (i_max - i_min) % n + 1):
        mask[(i_min + j) % n] = True
    return mask


def assign_branches(loop: Loop, model_cycle, how: str = "auto", log=print):
    """Decides, for every measured point, whether it lies on the up-stroke or the down-stroke.

    A measured loop has no time stamps, only (alpha, C) points; the model's loop is two curves,
    one per stroke, each a function of alpha. A point is compared with the curve of its own
    stroke: comparing it with the nearer curve instead would let a wrong model look right (a
    point of the down-stroke matched to the up-stroke wherever the two cross or lie close).

    how = "forward": the points are one trip around the loop in file order, in the direction of
        time (as digitized from a figure); the largest- and smallest-angle points split it into
        two arcs, and the arc that runs from the smallest angle to the largest is the up-stroke.
    how = "reverse": the same trip digitized against time: that arc is the down-stroke.
    how = "auto" (default): forward, unless reverse fits the model at the start values clearly
        better (RMS below AUTO_REVERSE_RATIO of forward's), per coefficient, reported in the log.
    how = "nearest": for points in no particular order: each point goes to the stroke whose curve
        of the start model is nearer to it, once, before the fit (weaker, see above).
    """
    alpha_m, values_m, _ = model_cycle
    for c, (alpha_p, value_p) in loop.points.items():
        if how == "nearest":
            (au, yu), (ad, yd) = model_branches(alpha_m, values_m[c])
            up = np.abs(np.interp(alpha_p, au, yu) - value_p) <= np.abs(np.interp(alpha_p, ad, yd) - value_p)
        else:
            forward = arcs_by_order(alpha_p)
            if how == "forward":
                up = forward
            elif how == "reverse":
                up = ~forward
            elif how == "auto":
                err = lambda mask: float(np.sum((on_branches(alpha_m, values_m[c], mask, alpha_p) - value_p) ** 2))
                e_fwd, e_rev = err(forward), err(~forward)
                # Reverse only when clearly better: where the two strokes lie close (a drag loop
                # below stall, say) the start model cannot tell, and file order is the better guess.
                reverse = e_rev < AUTO_REVERSE_RATIO**2 * e_fwd
                up = ~forward if reverse else forward
                n = len(alpha_p)
                log(f"  {loop.name} {c}: points taken in {'reverse' if reverse else 'forward'} file order "
                    f"(start-model RMS {math.sqrt(e_fwd / n):.4f} forward, {math.sqrt(e_rev / n):.4f} reverse)")
            else:
                raise IdentifyError(f"--branches {how!r}: use auto, forward, reverse or nearest")
        loop.upstroke[c] = up
        lo, hi = loop.mean_deg - loop.amplitude_deg, loop.mean_deg + loop.amplitude_deg
        outside = np.sum((alpha_p < lo - 0.5) | (alpha_p > hi + 0.5))
        if outside:
            log(f"  warning: {loop.name} {c}: {outside} points lie more than 0.5 deg outside the motion's "
                f"{lo:g}..{hi:g} deg (compared at the nearest end); check mean and amplitude")


# --------------------------------------------------------------------------- the fit


@dataclass
class FitResult:
    names: list  # fitted coefficient names
    start: dict
    fitted: dict  # every ONERA coefficient used, fitted or held
    sigma: dict  # 1-sigma of each fitted coefficient
    correlation: np.ndarray
    singular_values: dict  # per load: normalized singular values of the column-scaled Jacobian
    identifiability: dict  # name -> (status, reason)
    dropped: dict  # name -> reason, coefficients left out before the fit
    rms_start: dict  # (loop name, coefficient) -> RMS
    rms_fitted: dict
    noise: dict  # coefficient -> residual standard deviation at the solution (all loops)
    nfev: int
    iterations: int
    seconds: float
    message: str
    start_is_default: bool = True
    weakest: dict = field(default_factory=dict)  # per load: {name: component} of the weakest direction
    curves: dict = field(default_factory=dict)  # (loop, 'start'|'fitted') -> model cycle

    def start_values(self, model: str, loops, fixed=None) -> dict:
        """JSON-able start values for fmpy.simulate_fmu: the coefficients, the static-data
        settings they belong to, and the parameters held with --set (`fixed`)."""
        values = {n: float(v) for n, v in self.fitted.items()}
        values.update(fixed or {})
        values["model"] = ENUMS["model"][model]
        airfoils = {(l.airfoil, l.polar_file) for l in loops}
        if len(airfoils) == 1:
            airfoil, polar = airfoils.pop()
            values["airfoil"] = ENUMS["airfoil"][airfoil]
            if airfoil == "table":
                values["polar_file"] = polar
        return values


def loop_residuals(model: FmuLoopModel, loops, coefficients: dict, cycles_out=None):
    """Model minus measured at every measured point, per (loop, coefficient)."""
    res = {}
    for loop in loops:
        cycle = model.run(loop, coefficients)
        if cycles_out is not None:
            cycles_out[loop.name] = cycle
        alpha_m, values_m, _ = cycle
        for c, (alpha_p, value_p) in loop.points.items():
            res[(loop.name, c)] = on_branches(alpha_m, values_m[c], loop.upstroke[c], alpha_p) - value_p
    return res


def rms_of(res: dict) -> dict:
    return {key: float(np.sqrt(np.mean(r**2))) for key, r in res.items()}


def damping_penalty(coefs: dict, loads, min_damping: float, weight: float = 100.0):
    """Rows weight * max(0, min_damping - a0 / (2 r0)) for each load in `loads`, and their
    gradients ({name: d row / d name}), keeping each stall equation's damping ratio at dCz = 0
    at or above min_damping (see `identify`)."""
    rows, grads = [], []
    for load in loads:
        a0, r0 = coefs[f"{load}_a0"], coefs[f"{load}_r0"]
        gap = min_damping - a0 / (2.0 * r0)
        active = gap > 0
        rows.append(weight * gap if active else 0.0)
        grads.append({f"{load}_a0": -weight / (2.0 * r0) if active else 0.0,
                      f"{load}_r0": weight * a0 / (2.0 * r0**2) if active else 0.0})
    return np.array(rows), grads


def identify(model: FmuLoopModel, loops, fit=None, start=None, bounds=None, branches="auto",
             max_nfev=200, log=print, rel_step=1e-5, hold=(), tol=1e-6,
             min_damping=MIN_DAMPING_RATIO, progress: Progress | None = None) -> FitResult:
    """Fits the coefficients `fit` (names; default: every coefficient of each load that has
    measured points, less those in `hold`) to `loops`, from `start` (default: the paper's, the
    FMU's start values).

    Besides the box bounds, each stall equation's damping ratio at dCz = 0, a0 / (2 r0), is kept
    at or above `min_damping` by a penalty row w * max(0, min_damping - a0 / (2 r0)) (w = 100,
    against data rows of order 1): below the line flow the stall equations' forcing is zero and a
    lightly damped state rings at the frequency r0 V/b through the attached part of the loop,
    which no measured loop shows but a fit to one frame otherwise exploits. 0 switches it off.
    `progress`: updated by one per residual evaluation (a run of every loop)."""
    from scipy.optimize import least_squares

    t0 = time.perf_counter()
    start_is_default = not start or all(model.defaults[n] == v for n, v in start.items())
    start = {**model.defaults, **(start or {})}
    coefs_present = sorted({c for l in loops for c in l.points}, key=COEFFICIENTS.index)
    loads_present = {LOAD_OF[c] for c in coefs_present}
    if fit is None:
        fit = [n for load in ("lift", "moment", "drag") if load in loads_present for n in GROUPS[load]]
    fit = [n for n in fit if n not in hold]
    for n in fit:
        if n not in GROUP_OF:
            raise IdentifyError(f"--fit {n}: not an ONERA coefficient (one of {', '.join(GROUP_OF)})")
        if GROUP_OF[n] not in loads_present:
            raise IdentifyError(f"--fit {n}: acts on {GROUP_OF[n]} only, and no loop has "
                                f"{[c for c, l in LOAD_OF.items() if l == GROUP_OF[n]][0]} points")
    bounds = dict(bounds or {})
    lo = np.array([bounds.get(n, ROLE_BOUNDS[role(n)])[0] for n in fit])
    hi = np.array([bounds.get(n, ROLE_BOUNDS[role(n)])[1] for n in fit])
    x0 = np.clip(np.array([start[n] for n in fit]), lo, hi)
    scale = np.array([abs(start[n]) if start[n] != 0 else ROLE_SCALE[role(n)] for n in fit])

    for loop in loops:
        log(f"loop {loop.describe()}")
    # Start model: branches, periodicity, RMS.
    start_cycles = {}
    for loop in loops:
        cycle = model.run(loop, start)
        start_cycles[loop.name] = cycle
        worst = max(cycle[2].values())
        if worst > 1e-3:
            log(f"  warning: {loop.name}: the model's last cycle still differs from the one before by "
                f"{worst:.2e}; use more --cycles")
        assign_branches(loop, cycle, branches, log)
    res0 = {}
    for loop in loops:
        alpha_m, values_m, _ = start_cycles[loop.name]
        for c, (alpha_p, value_p) in loop.points.items():
            res0[(loop.name, c)] = on_branches(alpha_m, values_m[c], loop.upstroke[c], alpha_p) - value_p
    rms_start = rms_of(res0)
    keys = list(res0)
    # Each coefficient's residuals are divided by the spread of its measured values and by
    # sqrt(its number of points), so that CL, CM and CD weigh alike in the cost (they are fitted
    # by disjoint coefficients, so this changes the stopping test, not the optimum).
    weight = {}
    for c in coefs_present:
        vals = np.concatenate([l.points[c][1] for l in loops if c in l.points])
        weight[c] = 1.0 / (max(float(np.std(vals)), 1e-3) * math.sqrt(len(vals)))
    w_rows = np.concatenate([np.full(len(res0[k]), weight[k[1]]) for k in keys])
    row_coef = np.concatenate([np.full(len(res0[k]), COEFFICIENTS.index(k[1])) for k in keys])

    def coefficients_at(x):
        return {**start, **dict(zip(fit, map(float, x)))}

    n_data = len(w_rows)
    damped = [load for load in GROUPS if load in loads_present
              and ({f"{load}_a0", f"{load}_r0"} & set(fit)) and min_damping > 0]

    def penalty(coefs):
        return damping_penalty(coefs, damped, min_damping)

    def vector(res, coefs):
        return np.concatenate([np.concatenate([res[k] for k in keys]) * w_rows, penalty(coefs)[0]])

    cache = {}
    state = {"iteration": 0, "nfev": 0}

    def fun(x):
        key = x.tobytes()
        if key not in cache:
            state["nfev"] += 1
            if progress is not None:
                progress.update()
            cache.clear()
            coefs = coefficients_at(x)
            cache[key] = vector(loop_residuals(model, loops, coefs), coefs)
        return cache[key]

    # Forward differences, one FMU run per "colour": a lift, a moment and a drag coefficient are
    # perturbed together, since each moves its own coefficient's rows only.
    colours = []
    per_load = {load: [i for i, n in enumerate(fit) if GROUP_OF[n] == load] for load in GROUPS}
    for j in range(max(len(v) for v in per_load.values())):
        colours.append([v[j] for v in per_load.values() if j < len(v)])
    rows_of_param = [row_coef == COEFFICIENTS.index([c for c, l in LOAD_OF.items() if l == GROUP_OF[n]][0])
                     for n in fit]

    def jac(x):
        f0 = fun(x)
        J = np.zeros((len(f0), len(x)))
        for colour in colours:
            xp = x.copy()
            steps = {}
            for i in colour:
                h = rel_step * max(abs(x[i]), scale[i])
                if xp[i] + h > hi[i]:
                    h = -h
                xp[i] += h
                steps[i] = h
            coefs = coefficients_at(xp)
            fp = vector(loop_residuals(model, loops, coefs), coefs)
            state["nfev"] += 1
            if progress is not None:
                progress.update()
            for i, h in steps.items():
                J[:n_data][rows_of_param[i], i] = (fp - f0)[:n_data][rows_of_param[i]] / h
        for row, grad in enumerate(penalty(coefficients_at(x))[1]):
            for i, n in enumerate(fit):
                J[n_data + row, i] = grad.get(n, 0.0)
        state["iteration"] += 1
        r = f0[:n_data] / w_rows
        parts = ", ".join(f"{c.upper()} {math.sqrt(np.mean(r[row_coef == COEFFICIENTS.index(c)] ** 2)):.4f}"
                          for c in coefs_present)
        if progress is not None:
            progress.note(f"iteration {state['iteration']}, RMS {parts}")
        log(f"  iteration {state['iteration']:3d}: cost {0.5 * float(f0 @ f0):.6e}, RMS {parts} "
            f"({state['nfev']} FMU runs per loop, {time.perf_counter() - t0:.1f} s)")
        return J

    # Probe: coefficients that do not move the loop at all cannot be fitted (e.g. lift_d1 in the
    # modified model, whose Eq. 17 has no d term; or any stall coefficient if the loops never stall).
    J0 = jac(x0)
    dropped = {}
    for i, n in enumerate(fit):
        if not np.any(J0[:, i] != 0.0):
            dropped[n] = ("no effect on the loops: its Jacobian column is zero"
                          + (" (the modified model's Eq. 17 has no d term)" if n == "lift_d1" and model.model == "modified"
                             else ""))
    if dropped:
        for n, why in dropped.items():
            log(f"  {n} held at {start[n]:g}: {why}")
        keep = [i for i, n in enumerate(fit) if n not in dropped]
        fit = [fit[i] for i in keep]
        lo, hi, x0, scale = lo[keep], hi[keep], x0[keep], scale[keep]
        per_load = {load: [i for i, n in enumerate(fit) if GROUP_OF[n] == load] for load in GROUPS}
        colours = [[v[j] for v in per_load.values() if j < len(v)]
                   for j in range(max(len(v) for v in per_load.values()))]
        rows_of_param = [rows_of_param[i] for i in keep]
        J0 = J0[:, keep]
    if not fit:
        raise IdentifyError("nothing to fit: no coefficient changes the loops")
    first = {"J": J0, "x": x0.tobytes()}

    def jac_cached(x):
        if x.tobytes() == first["x"]:
            first["x"] = None
            return first["J"]
        return jac(x)

    log(f"fitting {len(fit)} coefficients ({', '.join(fit)}) to {len(keys)} measured curves")
    sol = least_squares(fun, x0, jac=jac_cached, bounds=(lo, hi), x_scale=scale, method="trf",
                        max_nfev=max_nfev, xtol=tol, ftol=tol, gtol=tol)
    x = sol.x
    fitted = coefficients_at(x)
    cycles = {}
    res = loop_residuals(model, loops, fitted, cycles)
    rms_fitted = rms_of(res)

    # Uncertainty: per load (their coefficients and residuals are disjoint), cov = s^2 (J^T J)^-1
    # with J of the unweighted residuals and s^2 = SSR / (n - p) of that load's residuals.
    J = sol.jac[:n_data] / w_rows[:, None]
    at_bound = {fit[i]: ("lower" if m < 0 else "upper") for i, m in enumerate(sol.active_mask) if m != 0}
    for load in damped:
        zeta = fitted[f"{load}_a0"] / (2 * fitted[f"{load}_r0"])
        if zeta < min_damping * 1.001:
            log(f"  {load}: the damping ratio a0/(2 r0) = {zeta:.3f} sits at its limit {min_damping:g} (--min-damping)")
    sigma, noise, singular, ident, weakest = {}, {}, {}, {}, {}
    corr = np.eye(len(fit))
    for c in coefs_present:
        cols = [i for i, n in enumerate(fit) if LOAD_OF[c] == GROUP_OF[n]]
        rows = row_coef == COEFFICIENTS.index(c)
        r = np.concatenate([res[k] for k in keys])[rows]
        n_pts, p = int(rows.sum()), len(cols)
        s2 = float(r @ r) / max(n_pts - p, 1)
        noise[c] = math.sqrt(s2)
        if not cols:
            continue
        Jc = J[np.ix_(rows, cols)]
        cov = s2 * np.linalg.pinv(Jc.T @ Jc)
        d = np.sqrt(np.maximum(np.diag(cov), 0.0))
        for a, i in enumerate(cols):
            sigma[fit[i]] = float(d[a])
            for b, j in enumerate(cols):
                corr[i, j] = cov[a, b] / (d[a] * d[b]) if d[a] > 0 and d[b] > 0 else float(a == b)
        js = Jc * np.array([max(abs(x[i]), scale[i]) for i in cols])[None, :]
        u, sv, vt = np.linalg.svd(js, full_matrices=False)
        singular[LOAD_OF[c]] = (sv / sv[0]).tolist() if sv[0] > 0 else sv.tolist()
        # The weakest direction: the combination of this load's coefficients the loops pin
        # down least (right singular vector of the smallest singular value).
        weakest[LOAD_OF[c]] = {fit[i]: float(vt[-1][a]) for a, i in enumerate(cols)}
        for a, i in enumerate(cols):
            rel = d[a] / max(abs(x[i]), 1e-12)
            share = abs(vt[-1][a])
            in_weak = len(sv) > 1 and sv[-1] < 1e-3 * sv[0] and share > 0.3
            if fit[i] in at_bound:
                ident[fit[i]] = (f"at its {at_bound[fit[i]]} bound",
                                 f"{(lo if at_bound[fit[i]] == 'lower' else hi)[i]:g} (--bounds); 1-sigma not meaningful")
            elif in_weak or rel > 0.25:
                if in_weak:
                    why = (f"in the near-null direction of the {LOAD_OF[c]} Jacobian (singular value "
                           f"{sv[-1] / sv[0]:.1e} of the largest)")
                elif rel > 1:
                    why = f"1-sigma {d[a]:.2g} exceeds its value"
                else:
                    why = f"1-sigma {100 * rel:.0f} % of its value"
                ident[fit[i]] = ("poorly identifiable", why)
            elif rel > 0.025:
                ident[fit[i]] = ("weakly identified", f"1-sigma {100 * rel:.1f} % (2-sigma above 5 %)")
            else:
                ident[fit[i]] = ("identified", f"1-sigma {100 * rel:.1f} %")
    fitted_all = {n: fitted[n] for n in model.defaults if GROUP_OF[n] in loads_present}
    result = FitResult(list(fit), {n: start[n] for n in fitted_all}, fitted_all, sigma, corr, singular, ident,
                       dropped, rms_start, rms_fitted, noise, state["nfev"], state["iteration"],
                       time.perf_counter() - t0, sol.message, start_is_default, weakest)
    for loop in loops:
        result.curves[(loop.name, "start")] = start_cycles[loop.name]
        result.curves[(loop.name, "fitted")] = cycles[loop.name]
    return result


# --------------------------------------------------------------------------- report and plot


def report(result: FitResult, loops, log=print):
    log(f"\n{result.message} ({result.iterations} iterations, {result.nfev} FMU runs per loop, "
        f"{result.seconds:.1f} s)")
    log(f"{'coefficient':<15} {'start':>10} {'fitted':>10} {'1-sigma':>10}  identifiability")
    for n, v in result.fitted.items():
        if n in result.sigma:
            status, why = result.identifiability.get(n, ("", ""))
            log(f"{n:<15} {result.start[n]:>10.4g} {v:>10.4g} {result.sigma[n]:>10.2g}  {status}: {why}")
        else:
            why = result.dropped.get(n, "held (not in --fit)")
            log(f"{n:<15} {result.start[n]:>10.4g} {v:>10.4g} {'-':>10}  {why}")
    for load, sv in result.singular_values.items():
        log(f"{load} Jacobian (columns scaled by the coefficients), singular values / largest: "
            + ", ".join(f"{s:.2e}" for s in sv))
        direction = sorted(result.weakest[load].items(), key=lambda kv: -abs(kv[1]))
        log(f"  weakest direction: " + " ".join(f"{v:+.2f} {n}" for n, v in direction if abs(v) >= 0.05))
    log(f"\n{'loop':<12} {'coef':<5} {'RMS start':>10} {'RMS fitted':>11}")
    for key in result.rms_start:
        log(f"{key[0]:<12} {key[1]:<5} {result.rms_start[key]:>10.4f} {result.rms_fitted[key]:>11.4f}")


def evaluate(model: FmuLoopModel, loops, coefficient_sets: dict, branches="auto", log=print):
    """RMS of model minus measured for each named set of coefficients ({label: {name: value}}),
    on every loop (e.g. loops not used in the fit); the branches are assigned with the first set.
    Returns ({label: {(loop, coefficient): RMS}}, {(loop, label): model cycle})."""
    rms, curves = {label: {} for label in coefficient_sets}, {}
    for loop in loops:
        for n, (label, coefs) in enumerate(coefficient_sets.items()):
            cycle = model.run(loop, {**model.defaults, **coefs})
            curves[(loop.name, label)] = cycle
            if n == 0:
                assign_branches(loop, cycle, branches, log)
            for c, (alpha_p, value_p) in loop.points.items():
                r = on_branches(cycle[0], cycle[1][c], loop.upstroke[c], alpha_p) - value_p
                rms[label][(loop.name, c)] = float(np.sqrt(np.mean(r**2)))
    return rms, curves


def plot_rows(rows, path: str, title: str = ""):
    """One row of panels per loop, one panel per measured coefficient. `rows`: (loop, caption,
    [(label, style, model cycle, {(loop, coefficient): RMS})])."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    coefs = [c for c in COEFFICIENTS if any(c in loop.points for loop, _, _ in rows)]
    fig, axes = plt.subplots(len(rows), len(coefs), figsize=(4.6 * len(coefs), 3.5 * len(rows)), squeeze=False)
    for r, (loop, caption, models) in enumerate(rows):
        for j, c in enumerate(coefs):
            ax = axes[r][j]
            if c in loop.points:
                a, v = loop.points[c]
                ax.plot(a, v, "o", ms=3.5, mfc="none", color="k", label="measured")
            for label, style, cycle, rms in models:
                extra = f" (RMS {rms[(loop.name, c)]:.3f})" if (loop.name, c) in rms else ""
                ax.plot(cycle[0], cycle[1][c], style, lw=1.4, label=label + extra)
            ax.set_xlabel("alpha (deg)")
            ax.set_ylabel(c.upper())
            ax.set_title(f"{loop.name}: M {loop.mach:g}, k {loop.k:g}{caption}", fontsize=10)
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    if title:
        fig.suptitle(title)
    # the title keeps a fixed 0.45 in above the panels, however many rows there are
    fig.tight_layout(rect=(0, 0, 1, 1 - 0.45 / fig.get_figheight()) if title else None)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot(result: FitResult, loops, path: str, predicted=None, title: str = ""):
    """Measured vs start (paper defaults) vs fitted, for the fitted loops and, if given,
    `predicted` = (loops, rms, curves) from `evaluate` with labels "start" and "fitted"."""
    start_label = "paper defaults" if result.start_is_default else "start values"
    rows = [(loop, " (fitted)", [(start_label, "--", result.curves[(loop.name, "start")], result.rms_start),
                                 ("fitted", "-", result.curves[(loop.name, "fitted")], result.rms_fitted)])
            for loop in loops]
    if predicted:
        p_loops, rms, curves = predicted
        rows += [(loop, " (predicted)", [(start_label, "--", curves[(loop.name, "start")], rms["start"]),
                                         ("fitted set", "-", curves[(loop.name, "fitted")], rms["fitted"])])
                 for loop in p_loops]
    plot_rows(rows, path, title)


# --------------------------------------------------------------------------- command line


def _name_values(items, what):
    out = {}
    for item in items or []:
        if "=" not in item:
            raise IdentifyError(f"{what} {item!r}: expected NAME=VALUE")
        k, v = item.split("=", 1)
        out[k.strip()] = v.strip()
    return out


def _fit_names(text: str):
    names = []
    for part in filter(None, (s.strip() for s in text.split(","))):
        names += GROUPS.get(part, [part])
    return names


def build_parser():
    ap = ArgumentParser(
        prog=PROG,
        description="Fit the ONERA stall coefficients of the DynamicStall FMU to measured pitching loops.",
        epilog="""loop keys (--loop "key=value,key=value,..."):
  data=FILE        CSV with alpha_deg and any of cl, cm, cd (repeat data= for several files)
  mach, k          Mach number and reduced frequency k = omega b / V of the loop
  mean, amplitude  alpha = mean + amplitude * motion(k tau), deg
  motion           sin (default) or cos
  semichord        b, m (default 0.2; the loops depend on k and M only)
  airfoil          naca0012 (default), naca23010 or table
  polar_file       for airfoil=table: the polar CSV (a path, or a name in the FMU's resources/)
  name             label in the report and plot (default: the first file's name up to '_')
Keys not given in a loop are taken from the options of the same name (--mach, --k, ...).

Which measured point is compared with which model value: every point is compared with the
model's last cycle at the same angle on the same stroke (up or down); --branches says how the
points are assigned to strokes (see docs/airfoils.md).

Progress: one step per residual evaluation (every loop run once); the total shown is
--max-nfev, an upper bound, so the ETA is one too. Exit status: 0 done, 1 the fit failed
(e.g. the FMU refused a coefficient set), 2 a bad argument (named on stderr).

Cross-validation of a joint, regularized fit (static stall region included) over several loops:
  scripts/identify --cross-validate [--loop ...]   (--cross-validate --help lists its options)

example (McAlister et al. 1982, frame 9217):
  scripts/identify --loop "data=data/mcalister1982/frame9217_cl.csv,mach=0.29,k=0.098,mean=15,amplitude=10" \\
      --fit lift --json out/fit_9217.json --plot out/fit_9217.png
""")
    ap.add_argument("--loop", action="append", required=True, metavar="LOOP", help="a measured loop to fit (keys below)")
    ap.add_argument("--predict", action="append", default=[], metavar="LOOP",
                    help="a measured loop not fitted, only compared (paper defaults vs fitted); repeatable")
    for key, help_ in (("mach", "Mach number"), ("k", "reduced frequency"), ("mean", "mean angle (deg)"),
                       ("amplitude", "amplitude (deg)")):
        ap.add_argument(f"--{key}", type=float, help=f"{help_} of every loop that does not give it")
    ap.add_argument("--motion", choices=("sin", "cos"), default="sin", help="default motion of the loops")
    ap.add_argument("--semichord", type=float, default=0.2, help="default semichord b, m")
    ap.add_argument("--airfoil", choices=tuple(ENUMS["airfoil"]), default="naca0012",
                    help="default static airfoil data")
    ap.add_argument("--polar-file", default="", help="default polar CSV for airfoil=table")
    ap.add_argument("--model", choices=("modified", "petot"), default="modified", help="ONERA model")
    ap.add_argument("--fit", default=None,
                    help="coefficients to fit: names and/or the groups lift, moment, drag, comma separated "
                         "(default: the groups of the measured coefficients)")
    ap.add_argument("--coefficients", default=None,
                    help="measured coefficients to use, e.g. cl,cm (default: all the files give)")
    ap.add_argument("--start", help="JSON of start values (e.g. a previous fit; default: the paper's values)")
    ap.add_argument("--set", action="append", metavar="NAME=VALUE",
                    help="hold an FMU parameter at a value (e.g. a coefficient you do not fit); repeatable")
    ap.add_argument("--bounds", action="append", metavar="NAME=LO:HI", help="bounds of a fitted coefficient")
    ap.add_argument("--branches", choices=("auto", "forward", "reverse", "nearest"), default="auto",
                    help="how measured points are assigned to the up- or down-stroke")
    ap.add_argument("--cycles", type=int, default=4,
                    help="cycles simulated from rest, 1 (>= 2: the last is compared, and with the one before)")
    ap.add_argument("--steps-per-cycle", type=int, default=240,
                    help="communication steps per cycle, 1 (> 0; rounded up to a multiple of 4, at least 8)")
    ap.add_argument("--speed-of-sound", type=float, default=330.0, help="m/s (> 0); V = M * this")
    ap.add_argument("--max-nfev", type=int, default=200,
                    help="most residual evaluations of the least-squares search, 1 (>= 1)")
    ap.add_argument("--min-damping", type=float, default=MIN_DAMPING_RATIO,
                    help="smallest damping ratio a0/(2 r0) of the fitted stall equations at dCz = 0, 1 "
                         "(>= 0; 0 = no limit)")
    ap.add_argument("--tol", type=float, default=1e-6,
                    help="least-squares stopping tolerance, relative (xtol = ftol = gtol; > 0)")
    ap.add_argument("--fmu", default=str(DEFAULT_FMU), help="the DynamicStall FMU")
    ap.add_argument("--json", default="out/identified.json", help="start values written here")
    ap.add_argument("--report", default=None, help="also write the fit's report (uncertainties, RMS) as JSON here")
    ap.add_argument("--plot", default="out/identified.png", help="PNG written here; '' for none")
    return ap


def check_arguments(ap: ArgumentParser, args):
    """Every argument before any work: numbers in range, loops readable and complete, the FMU
    there. Returns (loops, predict, start, fixed, hold, bounds, fit); a bad argument exits 2."""
    ap.check_at_least("--cycles", args.cycles, 2, "the last cycle is compared with the one before")
    ap.check_at_least("--steps-per-cycle", args.steps_per_cycle, 1)
    ap.check_positive("--speed-of-sound", args.speed_of_sound, "m/s")
    ap.check_at_least("--max-nfev", args.max_nfev, 1)
    ap.check_positive("--min-damping", args.min_damping, allow_zero=True)
    ap.check_positive("--tol", args.tol)
    ap.check_positive("--semichord", args.semichord, "m")
    if args.mach is not None:
        ap.check_positive("--mach", args.mach)
        ap.check_below("--mach", args.mach, 1.0, "a subsonic Mach number")
    if args.k is not None:
        ap.check_positive("--k", args.k)
    if args.mean is not None:
        ap.check_finite("--mean", args.mean, "deg")
    if args.amplitude is not None:
        ap.check_positive("--amplitude", args.amplitude, "deg")
    ap.check_output("--json", args.json)
    ap.check_output("--report", args.report)
    ap.check_output("--plot", args.plot)
    option = "--loop"
    try:
        defaults = {"mach": args.mach, "k": args.k, "mean": args.mean, "amplitude": args.amplitude,
                    "motion": args.motion, "semichord": args.semichord, "airfoil": args.airfoil,
                    "polar_file": args.polar_file}
        loops = [parse_loop(spec, defaults) for spec in args.loop]
        option = "--predict"
        predict = [parse_loop(spec, defaults) for spec in args.predict]
        if len({l.name for l in loops + predict}) != len(loops + predict):
            for i, l in enumerate(loops + predict):
                l.name = f"{l.name}#{i + 1}"
        option = "--coefficients"
        if args.coefficients:
            keep = [c.strip().lower() for c in args.coefficients.split(",")]
            for l in loops + predict:
                l.points = {c: v for c, v in l.points.items() if c in keep}
                if not l.points:
                    raise IdentifyError(f"loop {l.name}: none of --coefficients {args.coefficients} measured")
        option = "--start"
        start = {}
        if args.start:
            try:
                start = {k: float(v) for k, v in json.loads(pathlib.Path(args.start).read_text()).items()
                         if k in GROUP_OF}
            except (OSError, ValueError) as e:
                raise IdentifyError(f"{args.start}: {e}") from None
        option = "--set"
        fixed = {}
        for k, v in _name_values(args.set, "--set").items():
            try:
                fixed[k] = float(v)
            except ValueError:
                fixed[k] = v
        hold = {k for k in fixed if k in GROUP_OF}
        start.update({k: float(v) for k, v in fixed.items() if k in GROUP_OF})
        fixed = {k: v for k, v in fixed.items() if k not in GROUP_OF}
        option = "--bounds"
        bounds = {}
        for k, v in _name_values(args.bounds, "--bounds").items():
            try:
                lo, hi = (float(s) for s in v.split(":"))
            except ValueError:
                raise IdentifyError(f"{k}={v}: expected LO:HI") from None
            if not lo < hi:
                raise IdentifyError(f"{k}={v}: LO must be below HI")
            bounds[k] = (lo, hi)
        option = "--fit"
        fit = _fit_names(args.fit) if args.fit else None
        for n in fit or []:
            if n not in GROUP_OF:
                raise IdentifyError(f"{n}: not an ONERA coefficient (one of {', '.join(GROUP_OF)})")
        ap.arguments_checked()
    except IdentifyError as e:
        text = str(e)
        for prefix in (option, "--loop"):  # parse_loop names the option itself
            if text.startswith(prefix):
                text = text[len(prefix):].lstrip(": ")
                break
        ap.bad(option, text)
    if not pathlib.Path(args.fmu).is_file():
        ap.bad("--fmu", f"{args.fmu}: no FMU there (build it with scripts/build-fmu)")
    check_polar_files(ap, args, loops + predict)
    return loops, predict, start, fixed, hold, bounds, fit


def check_polar_files(ap: ArgumentParser, args, loops):
    """airfoil=table: each loop's polar_file is a file (parse_loop made it absolute) or a name
    in the FMU's resources/; else a bad argument, before the FMU refuses it in a run."""
    import zipfile

    tables = [l for l in loops if l.airfoil == "table" and not os.path.isfile(l.polar_file)]
    if not tables:
        return
    try:
        with zipfile.ZipFile(args.fmu) as zf:
            resources = {n.removeprefix("resources/") for n in zf.namelist() if n.startswith("resources/")}
    except (OSError, zipfile.BadZipFile) as e:
        ap.bad("--fmu", f"{args.fmu}: not an FMU ({e})")
    for l in tables:
        if l.polar_file not in resources:
            option = "--polar-file" if l.polar_file == args.polar_file else "--loop"
            ap.bad(option, f"loop {l.name}: polar_file {l.polar_file}: no such file, nor a file in the FMU's "
                           f"resources/ ({', '.join(sorted(r for r in resources if r)) or 'none'})")


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    if "--cross-validate" in argv:  # leave-one-loop-out cross-validation: its own options
        from . import identify_cv

        return identify_cv.main(argv)
    ap = build_parser()
    args = ap.parse_args(argv)
    loops, predict, start, fixed, hold, bounds, fit = check_arguments(ap, args)
    try:
        with FmuLoopModel(args.fmu, args.model, args.steps_per_cycle, args.cycles, args.speed_of_sound,
                          fixed) as model:
            with Progress(args.max_nfev, "identify", "evaluations") as progress:
                result = identify(model, loops, fit, start, bounds, args.branches, args.max_nfev, hold=hold,
                                  tol=args.tol, min_damping=args.min_damping, progress=progress)
            report(result, loops)
            predicted = None
            if predict:
                print("\npredictions of loops not fitted:")
                rms, curves = evaluate(model, predict, {"start": result.start, "fitted": result.fitted}, args.branches)
                predicted = (predict, rms, curves)
                print(f"{'loop':<12} {'coef':<5} {'RMS start':>10} {'RMS fitted':>11}")
                for key in rms["start"]:
                    print(f"{key[0]:<12} {key[1]:<5} {rms['start'][key]:>10.4f} {rms['fitted'][key]:>11.4f}")
            values = result.start_values(args.model, loops, fixed)
            out = pathlib.Path(args.json)
            out.parent.mkdir(parents=True, exist_ok=True)
            out.write_text(json.dumps(values, indent=2) + "\n")
            print(f"\nstart values for fmpy.simulate_fmu(start_values=...): {out}")
            if args.report:
                rep = {"fitted": result.fitted, "sigma": result.sigma, "identifiability": result.identifiability,
                       "dropped": result.dropped, "singular_values": result.singular_values,
                       "rms_start": {f"{a} {c}": v for (a, c), v in result.rms_start.items()},
                       "rms_fitted": {f"{a} {c}": v for (a, c), v in result.rms_fitted.items()},
                       "message": result.message}
                if predicted:
                    rep["predicted"] = {label: {f"{a} {c}": v for (a, c), v in r.items()}
                                        for label, r in predicted[1].items()}
                pathlib.Path(args.report).parent.mkdir(parents=True, exist_ok=True)
                pathlib.Path(args.report).write_text(json.dumps(rep, indent=2) + "\n")
                print(f"report: {args.report}")
            if args.plot:
                pathlib.Path(args.plot).parent.mkdir(parents=True, exist_ok=True)
                plot(result, loops, args.plot, predicted)
                print(f"plot: {args.plot}")
    except IdentifyError as e:
        return fail(ap.prog, str(e))
    return 0


if __name__ == "__main__":
    sys.exit(main())
