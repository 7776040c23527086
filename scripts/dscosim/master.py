"""A fixed-step co-simulation master for FMI 2.0 Co-Simulation FMUs, on fmpy's FMU2Slave.

It takes FMUs (with parameters), a list of connections and a communication step, and runs
them in one of two couplings:

* ``explicit`` (Gauss–Seidel): every FMU steps once per communication step; afterwards the
  inputs are set FMU by FMU in ``order`` from the outputs as they are at that moment, so an
  FMU later in the order already sees the inputs just set on the earlier ones (one sweep).
* ``implicit``: before each step the master saves every FMU's state (fmi2GetFMUstate),
  steps, exchanges (one sweep), and if the interface values changed by more than
  ``tolerance`` restores the states (fmi2SetFMUstate) and repeats the step with the new
  interface values, up to ``max_iterations``. The iterations are counted per step.

Inputs within a step: with ``interpolation="linear"`` the master gives each interpolated
connection a first derivative (fmi2SetRealInputDerivatives, order 1) when the target FMU
declares ``canInterpolateInputs``: in the implicit coupling the slope towards the current
iterate of the end value (a linear interpolation that converges to the trapezoidal
coupling), in the explicit coupling the slope of the last two communication points (an
extrapolation). ``interpolation="hold"`` holds every input over the step.

A connection sets a target input to ``offset + Σ gain·source``, where a source is an output
(``"fmu.variable"``) or a function of time (an external signal, such as a prescribed pitch).
Algebraic loops through direct feedthrough (added mass) are solved at the start time by
repeated sweeps until the interface converges; in the implicit coupling at every step.

A run never raises because the simulated system misbehaves: an FMI error, a non-finite value
or a value past its divergence limit ends it, and the result says when and why.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from ctypes import byref
from dataclasses import dataclass, field
from typing import Callable, Iterable, Sequence, Union

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy import calloc, free

Signal = Callable[[float], float]
Source = Union[str, Signal]

STATUS_NAMES = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]

# --------------------------------------------------------------------------- logging

# fmpy's native logger proxy formats the printf-style message; one Python callback per
# process files every message under its instance name.
_messages: dict[str, list[tuple[int, str, str]]] = {}


def _log(component_environment, instance_name, status, category, message):
    name = instance_name.decode("utf-8", "replace") if instance_name else ""
    text = message.decode("utf-8", "replace") if message else ""
    cat = category.decode("utf-8", "replace") if category else ""
    _messages.setdefault(name, []).append((int(status), cat, text))


_LOGGER = fmi2CallbackLoggerTYPE(_log)
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(free)


def _callbacks() -> fmi2CallbackFunctions:
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _LOGGER
    callbacks.allocateMemory = _ALLOCATE
    callbacks.freeMemory = _FREE
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(callbacks))
    except Exception:  # no native proxy: the unformatted message still arrives
        pass
    return callbacks


_counter = 0


def _unique(prefix: str) -> str:
    global _counter
    _counter += 1
    return f"{prefix}#{os.getpid()}.{_counter}"


# --------------------------------------------------------------------------- description


@dataclass
class Fmu:
    """One FMU of the co-simulation: a name for connections, the .fmu file (or an unzipped
    folder), parameter values by variable name (enumerations by item name or value)."""

    name: str
    path: str
    parameters: dict = field(default_factory=dict)


@dataclass
class Connection:
    """``target = offset + Σ gain·source`` for one Real input ``"fmu.variable"``.

    ``terms`` are ``(gain, source)`` pairs; a source is ``"fmu.variable"`` (an output) or a
    function of time. ``interpolate``: give this input a slope within a step when the
    coupling's interpolation is linear and the target FMU can interpolate inputs."""

    target: str
    terms: list = field(default_factory=list)
    offset: float = 0.0
    interpolate: bool = True


def connect(target: str, *terms, offset: float = 0.0, interpolate: bool = True) -> Connection:
    """A connection from terms given as a source (gain 1) or as ``(gain, source)``."""
    pairs = []
    for term in terms:
        if isinstance(term, tuple):
            gain, source = term
            pairs.append((float(gain), source))
        else:
            pairs.append((1.0, term))
    return Connection(target, pairs, float(offset), interpolate)


@dataclass
class Result:
    """What a run produced: the recorded values at every communication point reached."""

    time: np.ndarray
    values: dict
    #: implicit coupling: iterations of each step (explicit: 1 each)
    iterations: np.ndarray
    coupling: str
    step: float
    #: time at which the run stopped because the response diverged or an FMU failed
    diverged_at: float | None = None
    reason: str | None = None
    #: steps where the implicit iteration hit max_iterations without converging
    unconverged_steps: int = 0
    #: largest relative interface change left at the end of any step (implicit)
    worst_residual: float = 0.0
    #: sweeps needed to solve the loop at the start time
    initial_sweeps: int = 0
    #: implicit coupling: sweeps (exchanges at t + H) over the whole run
    sweeps: int = 0

    def __getitem__(self, name: str) -> np.ndarray:
        return self.values[name]


class CoSimulationError(Exception):
    """A problem with the set-up (unknown variable, bad option): raised before running."""


def _split(ref: str) -> tuple[str, str]:
    if "." not in ref:
        raise CoSimulationError(f"{ref!r}: expected 'fmu.variable'")
    fmu, var = ref.split(".", 1)
    return fmu, var


class _Slave:
    """One instantiated FMU with name-based access."""

    def __init__(self, spec: Fmu, workdir: str):
        self.spec = spec
        path = spec.path
        if os.path.isdir(path):
            self.unzipdir = path
        else:
            if not os.path.isfile(path):
                raise CoSimulationError(f"{spec.name}: FMU {path} not found")
            self.unzipdir = extract(path, unzipdir=os.path.join(workdir, spec.name))
        self.md = read_model_description(self.unzipdir)
        if self.md.coSimulation is None:
            raise CoSimulationError(f"{spec.name}: {path} is not a Co-Simulation FMU")
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.can_interpolate = bool(self.md.coSimulation.canInterpolateInputs)
        self.can_save_state = bool(self.md.coSimulation.canGetAndSetFMUstate)
        self.instance_name = _unique(spec.name)
        self.fmu = FMU2Slave(
            guid=self.md.guid,
            unzipDirectory=self.unzipdir,
            modelIdentifier=self.md.coSimulation.modelIdentifier,
            instanceName=self.instance_name,
        )
        self.callbacks = _callbacks()
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=True)
        self.fmu.setDebugLogging(True, ["logStatusWarning", "logStatusError", "logStatusFatal"])
        self.alive = True

    def vr(self, name: str) -> int:
        v = self.vars.get(name)
        if v is None:
            raise CoSimulationError(f"{self.spec.name} has no variable {name!r}")
        return v.valueReference

    def set_parameter(self, name: str, value):
        v = self.vars.get(name)
        if v is None:
            raise CoSimulationError(f"{self.spec.name} has no variable {name!r}")
        if v.type == "Real":
            self.fmu.setReal([v.valueReference], [float(value)])
        elif v.type in ("Integer", "Enumeration"):
            if isinstance(value, str):
                items = {i.name: int(i.value) for i in v.declaredType.items} if v.declaredType else {}
                if value not in items:
                    raise CoSimulationError(f"{self.spec.name}.{name}: no item {value!r} (items: {list(items)})")
                value = items[value]
            self.fmu.setInteger([v.valueReference], [int(value)])
        elif v.type == "Boolean":
            self.fmu.setBoolean([v.valueReference], [bool(value)])
        elif v.type == "String":
            self.fmu.setString([v.valueReference], [str(value)])
        else:
            raise CoSimulationError(f"{self.spec.name}.{name}: unsupported type {v.type}")

    def messages(self, min_status: int = 2) -> list[str]:
        return [f"[{STATUS_NAMES[s] if 0 <= s < 6 else s}] {t}" for s, _, t in _messages.get(self.instance_name, [])
                if s >= min_status]

    def free(self):
        if not self.alive:
            return
        self.alive = False
        try:
            self.fmu.terminate()
        except Exception:
            pass
        try:
            self.fmu.freeInstance()
        except Exception:
            pass
        _messages.pop(self.instance_name, None)


class CoSimulation:
    """A fixed-step co-simulation of `fmus` through `connections` (see the module doc).

    Options: ``step`` (s), ``coupling`` ("explicit" or "implicit"), ``tolerance`` (relative
    change of every interface value between two iterations, implicit), ``max_iterations``,
    ``interpolation`` ("linear" or "hold"), ``order`` (names of the FMUs in the order their
    inputs are set in a sweep; default: the order of ``fmus``), ``record`` ("fmu.variable"
    names recorded at every communication point), ``limits`` ({"fmu.variable": bound}: a
    run whose |value| exceeds its bound has diverged), ``start_time``."""

    def __init__(self, fmus: Sequence[Fmu], connections: Sequence[Connection], step: float,
                 coupling: str = "implicit", tolerance: float = 1e-10, max_iterations: int = 30,
                 interpolation: str = "linear", order: Sequence[str] | None = None,
                 record: Sequence[str] = (), limits: dict | None = None, start_time: float = 0.0):
        if coupling not in ("explicit", "implicit"):
            raise CoSimulationError(f"coupling {coupling!r}: 'explicit' or 'implicit'")
        if interpolation not in ("linear", "hold"):
            raise CoSimulationError(f"interpolation {interpolation!r}: 'linear' or 'hold'")
        if not (step > 0 and math.isfinite(step)):
            raise CoSimulationError(f"step {step}: must be a finite number > 0")
        if not (tolerance > 0):
            raise CoSimulationError(f"tolerance {tolerance}: must be > 0")
        if max_iterations < 1:
            raise CoSimulationError(f"max_iterations {max_iterations}: must be >= 1")
        self.specs = list(fmus)
        names = [f.name for f in self.specs]
        if len(set(names)) != len(names):
            raise CoSimulationError(f"FMU names must be unique: {names}")
        self.connections = list(connections)
        self.step = float(step)
        self.coupling = coupling
        self.tolerance = float(tolerance)
        self.max_iterations = int(max_iterations)
        self.interpolation = interpolation
        self.order = list(order) if order is not None else names
        if sorted(self.order) != sorted(names):
            raise CoSimulationError(f"order {self.order} must name every FMU once: {names}")
        self.record = list(record)
        self.limits = dict(limits or {})
        self.start_time = float(start_time)
        for ref in [c.target for c in self.connections] + self.record + list(self.limits):
            if _split(ref)[0] not in names:
                raise CoSimulationError(f"{ref!r}: no FMU named {_split(ref)[0]!r} (FMUs: {names})")
        for c in self.connections:
            for _, s in c.terms:
                if isinstance(s, str) and _split(s)[0] not in names:
                    raise CoSimulationError(f"{s!r}: no FMU named {_split(s)[0]!r}")

    # ------------------------------------------------------------------ set-up

    def _build(self, workdir: str):
        self.slaves = {}
        for spec in self.specs:
            self.slaves[spec.name] = _Slave(spec, workdir)
        # Per target FMU, in sweep order: its connections, with value references resolved.
        self.plan = []
        for name in self.order:
            conns = [c for c in self.connections if _split(c.target)[0] == name]
            if not conns:
                continue
            target = self.slaves[name]
            target_vrs = [target.vr(_split(c.target)[1]) for c in conns]
            for c in conns:
                v = target.vars[_split(c.target)[1]]
                if v.type != "Real" or v.causality != "input":
                    raise CoSimulationError(f"{c.target} is not a Real input")
            sources: dict[str, list[str]] = {}
            for c in conns:
                for _, s in c.terms:
                    if isinstance(s, str):
                        f, var = _split(s)
                        self.slaves[f].vr(var)
                        if var not in sources.setdefault(f, []):
                            sources[f].append(var)
            reads = [(f, [self.slaves[f].vr(v) for v in vs], vs) for f, vs in sources.items()]
            interp = [i for i, c in enumerate(conns) if c.interpolate and target.can_interpolate]
            self.plan.append((name, conns, target_vrs, reads, interp))
        self.record_plan = {}
        for ref in self.record:
            f, var = _split(ref)
            self.record_plan.setdefault(f, []).append((ref, self.slaves[f].vr(var)))
        self.limit_plan = []
        for ref, bound in self.limits.items():
            f, var = _split(ref)
            self.limit_plan.append((ref, f, self.slaves[f].vr(var), float(bound)))
        if self.coupling == "implicit":
            for s in self.slaves.values():
                if not s.can_save_state:
                    raise CoSimulationError(
                        f"{s.spec.name}: the implicit coupling needs canGetAndSetFMUstate")

    def _initialize(self):
        for spec in self.specs:
            s = self.slaves[spec.name]
            s.fmu.setupExperiment(startTime=self.start_time)
            for k, v in spec.parameters.items():
                s.set_parameter(k, v)
            s.fmu.enterInitializationMode()
        # The interface at the start time: sweep until it stops changing (algebraic loops).
        previous = None
        sweeps = 0
        for sweeps in range(1, 101):
            values = self._sweep(self.start_time)
            if previous is None:
                self.peaks = [[abs(x) for x in xs] for xs in values]
            self._update_peaks(values)
            if previous is not None and self._change(previous, values) <= self.tolerance:
                break
            previous = values
        self.initial_sweeps = sweeps
        for spec in self.specs:
            self.slaves[spec.name].fmu.exitInitializationMode()
        # Outputs after initialization can differ (e.g. FMUs that reset on exit): one more sweep.
        return self._sweep(self.start_time)

    # ------------------------------------------------------------------ exchange

    def _sweep(self, t: float) -> list:
        """Sets every connected input in sweep order from the current outputs; returns the
        values set, per plan entry."""
        out = []
        for name, conns, target_vrs, reads, _ in self.plan:
            current = {}
            for f, vrs, vars_ in reads:
                got = self.slaves[f].fmu.getReal(vrs)
                for var, x in zip(vars_, got):
                    current[f"{f}.{var}"] = x
            values = []
            for c in conns:
                x = c.offset
                for gain, s in c.terms:
                    x += gain * (current[s] if isinstance(s, str) else s(t))
                values.append(x)
            for c, x in zip(conns, values):
                if not math.isfinite(x):
                    raise _Diverged(f"{c.target} = {x} at t = {t} s (not finite)")
            self.slaves[name].fmu.setReal(target_vrs, values)
            out.append(values)
        return out

    def _set_slopes(self, start: list, end: list | None):
        """Input derivatives of order 1 for the interpolated connections: (end − start)/H."""
        if self.interpolation != "linear" or end is None:
            return
        for (name, conns, target_vrs, _, interp), u0, u1 in zip(self.plan, start, end):
            if not interp:
                continue
            vrs = [target_vrs[i] for i in interp]
            slopes = [(u1[i] - u0[i]) / self.step for i in interp]
            self.slaves[name].fmu.setRealInputDerivatives(vrs, [1] * len(vrs), slopes)

    def _change(self, a: list, b: list) -> float:
        """Largest relative change between two sets of interface values."""
        worst = 0.0
        for k, (xa, xb) in enumerate(zip(a, b)):
            for i, (p, q) in enumerate(zip(xa, xb)):
                scale = max(abs(q), 1e-3 * self.peaks[k][i], 1e-300)
                worst = max(worst, abs(q - p) / scale)
        return worst

    def _update_peaks(self, values: list):
        for k, xs in enumerate(values):
            for i, x in enumerate(xs):
                if abs(x) > self.peaks[k][i]:
                    self.peaks[k][i] = abs(x)

    def _record(self, t: float, rows: dict):
        got = {f: self.slaves[f].fmu.getReal([vr for _, vr in items]) for f, items in self.record_plan.items()}
        rows["time"].append(t)
        for f, items in self.record_plan.items():
            for (ref, _), x in zip(items, got[f]):
                rows[ref].append(x)

    def _check_limits(self, t: float):
        for ref, f, vr, bound in self.limit_plan:
            x = self.slaves[f].fmu.getReal([vr])[0]
            if not math.isfinite(x):
                raise _Diverged(f"{ref} = {x} at t = {t:.6g} s (not finite)")
            if abs(x) > bound:
                raise _Diverged(f"|{ref}| = {abs(x):.6g} exceeds its bound {bound:g} at t = {t:.6g} s")

    # ------------------------------------------------------------------ stepping

    def _step_all(self, t: float):
        for name in self.order:
            self.slaves[name].fmu.doStep(t, self.step)

    def _explicit_step(self, t: float, u_now: list, u_before: list | None) -> tuple[list, int, float]:
        if u_before is not None:
            # Extrapolation: the slope of the last two communication points.
            self._set_slopes(u_before, u_now)
        self._step_all(t)
        return self._sweep(t + self.step), 1, 0.0

    def _solve_loop(self, t: float) -> tuple[list, int]:
        """Sweeps at one communication point until the interface values stop changing
        (algebraic loops through direct feedthrough), at most `max_iterations` sweeps."""
        values = self._sweep(t)
        for sweeps in range(2, self.max_iterations + 1):
            again = self._sweep(t)
            change = self._change(values, again)
            values = again
            if change <= 0.1 * self.tolerance:
                return values, sweeps
        return values, self.max_iterations

    def _scales(self, values: list) -> np.ndarray:
        """Per interface value, the scale of `_change` at `values` (1 where everything is 0)."""
        flat = [max(abs(x), 1e-3 * p) for xs, ps in zip(values, self.peaks) for x, p in zip(xs, ps)]
        return np.asarray([s if s > 0 else 1.0 for s in flat])

    @staticmethod
    def _flat(values: list) -> np.ndarray:
        return np.asarray([x for xs in values for x in xs], dtype=float)

    def _implicit_step(self, t: float, u_now: list, u_before: list | None) -> tuple[list, int, float]:
        """Fixed-point iteration on the interface values at t + H with Aitken's dynamic
        relaxation (the standard accelerator of partitioned coupling): each iteration
        restores the states, steps with the slopes towards the current guess, solves the
        loop at t + H, and relaxes the guess towards the result."""
        saved = {name: s.fmu.getFMUstate() for name, s in self.slaves.items()}
        try:
            # Predictor for the end values: linear extrapolation (hold at the first step).
            if u_before is None:
                guess = [list(x) for x in u_now]
            else:
                guess = [[2 * a - b for a, b in zip(xa, xb)] for xa, xb in zip(u_now, u_before)]
            change = math.inf
            relaxation = 1.0
            residual_before = None
            scales = None
            for k in range(1, self.max_iterations + 1):
                if k > 1:
                    for name, s in self.slaves.items():
                        s.fmu.setFMUstate(saved[name])
                self._set_slopes(u_now, guess)
                self._step_all(t)
                end, sweeps = self._solve_loop(t + self.step)
                self.sweeps += sweeps
                change = self._change(guess, end)
                if change <= self.tolerance:
                    return end, k, change
                if scales is None:
                    scales = self._scales(end)
                residual = (self._flat(end) - self._flat(guess)) / scales
                if residual_before is not None:
                    d = residual - residual_before
                    dd = float(d @ d)
                    if dd > 0:
                        relaxation = -relaxation * float(residual_before @ d) / dd
                residual_before = residual
                guess = [[g + relaxation * (e - g) for g, e in zip(xg, xe)] for xg, xe in zip(guess, end)]
            return end, -self.max_iterations, change
        finally:
            for name, s in self.slaves.items():
                try:
                    s.fmu.freeFMUstate(saved[name])
                except Exception:
                    pass

    def run(self, stop_time: float) -> Result:
        """Runs from the start time to `stop_time` (rounded to whole steps)."""
        n_steps = int(round((stop_time - self.start_time) / self.step))
        rows = {"time": []}
        for ref in self.record:
            rows[ref] = []
        iterations = []
        diverged_at = None
        reason = None
        unconverged = 0
        worst = 0.0
        self.initial_sweeps = 0
        self.sweeps = 0
        workdir = tempfile.mkdtemp(prefix="dscosim-")
        t = self.start_time
        try:
            try:
                self._build(workdir)
            except CoSimulationError:
                raise
            except Exception as e:
                raise CoSimulationError(f"cannot instantiate the FMUs: {e}") from e
            try:
                u_now = self._initialize()
                self._update_peaks(u_now)
                self._check_limits(t)
                self._record(t, rows)
                u_before = None
                stepper = self._implicit_step if self.coupling == "implicit" else self._explicit_step
                for k in range(n_steps):
                    t = self.start_time + k * self.step
                    u_next, its, change = stepper(t, u_now, u_before)
                    if its < 0:
                        unconverged += 1
                        its = -its
                    worst = max(worst, change)
                    iterations.append(its)
                    t = self.start_time + (k + 1) * self.step
                    u_before, u_now = u_now, u_next
                    self._update_peaks(u_now)
                    self._check_limits(t)
                    self._record(t, rows)
            except _Diverged as e:
                diverged_at, reason = t, str(e)
            except CoSimulationError:
                raise
            except Exception as e:  # an FMI error (fmpy raises), or anything the FMUs refused
                detail = "; ".join(m for s in self.slaves.values() for m in s.messages()[-3:])
                diverged_at, reason = t, f"{type(e).__name__}: {e}" + (f" — {detail}" if detail else "")
        finally:
            for s in getattr(self, "slaves", {}).values():
                s.free()
            shutil.rmtree(workdir, ignore_errors=True)
        values = {ref: np.asarray(rows[ref], dtype=float) for ref in self.record}
        return Result(
            time=np.asarray(rows["time"], dtype=float),
            values=values,
            iterations=np.asarray(iterations, dtype=int),
            coupling=self.coupling,
            step=self.step,
            diverged_at=diverged_at,
            reason=reason,
            unconverged_steps=unconverged,
            worst_residual=worst,
            initial_sweeps=self.initial_sweeps,
            sweeps=self.sweeps,
        )


class _Diverged(Exception):
    pass


def run(fmus: Iterable[Fmu], connections: Iterable[Connection], step: float, stop_time: float, **options) -> Result:
    """One-call form: ``CoSimulation(fmus, connections, step, **options).run(stop_time)``."""
    return CoSimulation(list(fmus), list(connections), step, **options).run(stop_time)
