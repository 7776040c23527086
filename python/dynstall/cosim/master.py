"""A fixed-step co-simulation master for FMI 2.0 Co-Simulation FMUs, on fmpy's FMU2Slave.

It takes FMUs (with parameters), a list of connections and a communication step, and runs
them in one of two couplings:

* ``explicit`` (Gauss–Seidel): every FMU steps once per communication step; afterwards the
  inputs are set FMU by FMU in ``order`` from the outputs as they are at that moment, so an
  FMU later in the order already sees the inputs just set on the earlier ones (one sweep).
* ``implicit``: before each step the master saves every FMU's state (fmi2GetFMUstate),
  steps, exchanges (one sweep), and if the interface values that enter the step changed by
  more than ``tolerance`` (relative) restores the states (fmi2SetFMUstate) and repeats the
  step with updated values, up to ``max_iterations``; the update is the interface
  quasi-Newton method IQN-ILS (Degroote, Bathe & Vierendeels 2009), which for a linear
  interface of n values converges in n + 1 iterations. A last sweep settles the values
  that do not enter the step. Iterations are counted per step, steps that stop without
  converging (iteration cap, or stagnation where the FMUs' steps are not smooth in their
  inputs) are counted and their residual reported.
  With ``jacobian="fmu"`` the update is instead Newton's method on the whole interface at
  t + H, R(u) = S(u) − u (S: the values formed from the outputs with every input set to u),
  with ∂S/∂u assembled from the FMUs' fmi2GetDirectionalDerivative at the communication point
  (their direct feedthrough, e.g. DynamicStall ∂(lift, moment)/∂(its inputs), AirfoilSection
  ∂(its outputs)/∂(lift, moment)) through the connections' gains, plus the response of an FMU's
  state at t + H to the end values it is stepped towards (from its Model Exchange Jacobians,
  see `CoSimulation._build_step_response`), and a least-squares secant correction from the
  iterations of the step; ``"fmu-plain"`` is the Newton step with the feedthrough alone.

Inputs within a step, per connection (``within_step``), when the master's
``interpolation`` is "linear" (with "hold" every input is held at its value at t):

* ``"slope"`` (default): the value at t and a first derivative (fmi2SetRealInputDerivatives,
  order 1) when the target FMU declares ``canInterpolateInputs`` (else held): the slope
  towards the end value — in the implicit coupling its current iterate (a linear
  interpolation), in the explicit coupling extrapolated from the last two points;
* ``"mean"``: the input is set, for the step, to the mean of its values at t and t + H (the
  end value as above; a connection fed only by time signals gets its exact end value). For
  an input an FMU holds over its step — such as an acceleration that it integrates with the
  value and rate at t — this is the midpoint rule: second order instead of first;
* ``"hold"``: the value at t.

After each step the exchange sets the instantaneous values at t + H again.

A connection sets a target input to ``offset + Σ gain·source``, where a source is an output
(``"fmu.variable"``) or a function of time (an external signal, such as a prescribed pitch).
Algebraic loops through direct feedthrough (added mass) are solved at the start time by
repeated sweeps until the interface converges; in the implicit coupling at every step (an
FMU's direct-feedthrough outputs at t + H see the guessed end inputs, so the loop closes
through the same iteration); the explicit coupling lags it by one sweep.

A set-up the FMUs refuse (unknown variables, parameters or start values refused in
initialization) raises CoSimulationError before any step: it is never a divergence.
A run never raises because the simulated system misbehaves: an FMI error, a non-finite value
or a value past its divergence limit ends it, and the result says when and why.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
from dataclasses import dataclass, field
from typing import Callable, Iterable, Sequence, Union

import numpy as np
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import fmi2Integer, fmi2Real, fmi2ValueReference

from ..fmu import Fmu as _Package
from ..fmu import FmuVariableError, status_name

Signal = Callable[[float], float]

#: how the implicit coupling updates its interface guess (see the module doc):
#: "iqn" IQN-ILS; "fmu" Newton with the FMUs' feedthrough Jacobians (fmi2GetDirectionalDerivative)
#: and a least-squares secant correction; "fmu-plain" the same Newton without the correction.
JACOBIANS = ("iqn", "fmu", "fmu-plain")
Source = Union[str, Signal]

# Logging: the package's FMU helper (dynstall.fmu) files every message under its instance
# name; a slave keeps its last 200 (what a failure report needs).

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
    function of time. ``within_step``: "slope", "mean" or "hold" (see the module doc)."""

    target: str
    terms: list = field(default_factory=list)
    offset: float = 0.0
    within_step: str = "slope"


def connect(target: str, *terms, offset: float = 0.0, within_step: str = "slope") -> Connection:
    """A connection from terms given as a source (gain 1) or as ``(gain, source)``."""
    pairs = []
    for term in terms:
        if isinstance(term, tuple):
            gain, source = term
            pairs.append((float(gain), source))
        else:
            pairs.append((1.0, term))
    if within_step not in ("slope", "mean", "hold"):
        raise CoSimulationError(f"{target}: within_step {within_step!r}: 'slope', 'mean' or 'hold'")
    return Connection(target, pairs, float(offset), within_step)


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
    """One instantiated FMU with name-based access, and a fast path for the per-step
    exchange: fmi2GetReal/fmi2SetReal/fmi2SetRealInputDerivatives/fmi2DoStep called on
    preallocated ctypes arrays through the library fmpy loaded (fmpy's list-based wrappers
    cost more than the FMUs' own work here)."""

    def __init__(self, spec: Fmu, workdir: str):
        self.spec = spec
        path = spec.path
        if os.path.isdir(path):
            unzip_dir = None
        elif os.path.isfile(path):
            unzip_dir = os.path.join(workdir, spec.name)
        else:
            raise CoSimulationError(f"{spec.name}: FMU {path} not found")
        self.package = _Package(path, unzip_dir=unzip_dir)
        self.unzipdir = str(self.package.unzip_dir)
        self.md = self.package.md
        if self.md.coSimulation is None:
            raise CoSimulationError(f"{spec.name}: {path} is not a Co-Simulation FMU")
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.can_interpolate = bool(self.md.coSimulation.canInterpolateInputs)
        self.can_save_state = bool(self.md.coSimulation.canGetAndSetFMUstate)
        # loggingOn = false: only the status categories (warning, discard, error, fatal) log.
        self.instance = self.package.new(name=_unique(spec.name), logging_on=False, keep_last=200,
                                         label=spec.name)
        self.instance_name = self.instance.name
        self.fmu = self.instance.fmu
        self.alive = True
        self.component = self.fmu.component
        dll = self.fmu.dll
        self._get_real = dll.fmi2GetReal
        self._set_real = dll.fmi2SetReal
        self._set_derivatives = dll.fmi2SetRealInputDerivatives
        self._do_step = dll.fmi2DoStep
        self.provides_directional_derivative = bool(self.md.coSimulation.providesDirectionalDerivative)
        self._directional = dll.fmi2GetDirectionalDerivative if self.provides_directional_derivative else None

    def vr(self, name: str) -> int:
        try:
            return self.instance.vr(name)
        except FmuVariableError as e:
            raise CoSimulationError(str(e)) from None

    def set_parameter(self, name: str, value):
        try:
            self.instance.set(name, value)
        except FmuVariableError as e:
            raise CoSimulationError(str(e)) from None

    def _check(self, function: str, status: int):
        if status > 1:
            raise FMICallException(function=f"{self.spec.name}: {function}", status=status)

    def get(self, vrs, values) -> None:
        """fmi2GetReal into a preallocated array."""
        self._check("fmi2GetReal", self._get_real(self.component, vrs, len(vrs), values))

    def set(self, vrs, values) -> None:
        self._check("fmi2SetReal", self._set_real(self.component, vrs, len(vrs), values))

    def set_derivatives(self, vrs, orders, values) -> None:
        self._check("fmi2SetRealInputDerivatives", self._set_derivatives(self.component, vrs, len(vrs), orders, values))

    def feedthrough(self, unknowns, knowns, seed, out, matrix: np.ndarray) -> None:
        """∂unknowns/∂knowns at the current communication point into `matrix` (one
        fmi2GetDirectionalDerivative per known, a unit seed): the direct feedthrough."""
        n = len(unknowns)
        for j in range(len(knowns)):
            seed[j] = 1.0
            self._check("fmi2GetDirectionalDerivative",
                        self._directional(self.component, unknowns, n, knowns, len(knowns), seed, out))
            seed[j] = 0.0
            matrix[:, j] = out[:n]

    def do_step(self, t: float, h: float) -> None:
        self._check("fmi2DoStep", self._do_step(self.component, t, h, 0))

    def messages(self, min_status: int = 2) -> list[str]:
        return [f"[{status_name(s)}] {t}" for s, _, t in self.instance.messages if s >= min_status]

    def free(self):
        if not self.alive:
            return
        self.alive = False
        self.instance.free()


class _Read:
    """Outputs of one source FMU read in one call into a preallocated array."""

    def __init__(self, slave: _Slave, vrs: list[int]):
        self.slave = slave
        self.vrs = (fmi2ValueReference * len(vrs))(*vrs)
        self.values = (fmi2Real * len(vrs))()


class _Target:
    """The connections into one FMU: how each value is formed, and the arrays to set them."""

    def __init__(self, slave: _Slave, conns: list, vrs: list[int], terms: list, sloped: list[int],
                 averaged: list[int]):
        self.slave = slave
        self.conns = conns
        self.vrs = (fmi2ValueReference * len(vrs))(*vrs)
        self.values = (fmi2Real * len(vrs))()
        #: per connection: (offset, [(gain, read index, position) or (gain, signal, None)])
        self.terms = terms
        #: connections given a slope within a step, and those set to their mean over it
        self.sloped = sloped
        self.averaged = averaged
        #: averaged connections fed by time signals only (their end value is exact)
        self.signal_only = [i for i in averaged if all(pos is None for _, _, pos in terms[i][1])]
        n = len(sloped)
        self.derivative_vrs = (fmi2ValueReference * n)(*[vrs[i] for i in sloped])
        self.derivative_orders = (fmi2Integer * n)(*([1] * n))
        self.derivative_values = (fmi2Real * n)()
        self.mean_vrs = (fmi2ValueReference * len(averaged))(*[vrs[i] for i in averaged])
        self.mean_values = (fmi2Real * len(averaged))()

    def signal_value(self, i: int, t: float) -> float:
        offset, ts = self.terms[i]
        return offset + sum(gain * k(t) for gain, k, _ in ts)


class CoSimulation:
    """A fixed-step co-simulation of `fmus` through `connections` (see the module doc).

    Options: ``step`` (s), ``coupling`` ("explicit" or "implicit"), ``tolerance`` (relative
    change of every interface value between two iterations, implicit), ``max_iterations``,
    ``interpolation`` ("linear" or "hold"), ``order`` (names of the FMUs in the order their
    inputs are set in a sweep; default: the order of ``fmus``), ``record`` ("fmu.variable"
    names recorded at every communication point), ``limits`` ({"fmu.variable": bound}: a
    run whose |value| exceeds its bound has diverged), ``start_time``, ``jacobian`` (implicit:
    "iqn", "fmu" or "fmu-plain", see `JACOBIANS` and the module doc)."""

    def __init__(self, fmus: Sequence[Fmu], connections: Sequence[Connection], step: float,
                 coupling: str = "implicit", tolerance: float = 1e-10, max_iterations: int = 30,
                 interpolation: str = "linear", order: Sequence[str] | None = None,
                 record: Sequence[str] = (), limits: dict | None = None, start_time: float = 0.0,
                 jacobian: str = "iqn"):
        if coupling not in ("explicit", "implicit"):
            raise CoSimulationError(f"coupling {coupling!r}: 'explicit' or 'implicit'")
        if interpolation not in ("linear", "hold"):
            raise CoSimulationError(f"interpolation {interpolation!r}: 'linear' or 'hold'")
        if jacobian not in JACOBIANS:
            raise CoSimulationError(f"jacobian {jacobian!r}: one of {', '.join(repr(j) for j in JACOBIANS)}")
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
        self.jacobian = jacobian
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
        # The sweep: per target FMU in `order`, its connections with references resolved.
        # Interface values are one flat vector, target by target, connection by connection.
        self.targets = []
        for name in self.order:
            conns = [c for c in self.connections if _split(c.target)[0] == name]
            if not conns:
                continue
            target = self.slaves[name]
            for c in conns:
                v = target.vars.get(_split(c.target)[1])
                if v is None or v.type != "Real" or v.causality != "input":
                    raise CoSimulationError(f"{c.target} is not a Real input")
            # Outputs this target needs, grouped by source FMU (read once per sweep step).
            wanted: dict[str, list[str]] = {}
            for c in conns:
                for _, src in c.terms:
                    if isinstance(src, str):
                        f, var = _split(src)
                        self.slaves[f].vr(var)
                        if var not in wanted.setdefault(f, []):
                            wanted[f].append(var)
            reads = []
            for f, vars_ in wanted.items():
                r = _Read(self.slaves[f], [self.slaves[f].vr(v) for v in vars_])
                reads.append((r, {v: i for i, v in enumerate(vars_)}))
            terms = []
            for c in conns:
                ts = []
                for gain, src in c.terms:
                    if isinstance(src, str):
                        f, var = _split(src)
                        k = next(j for j, (r, _) in enumerate(reads) if r.slave is self.slaves[f])
                        ts.append((gain, k, reads[k][1][var]))
                    else:
                        ts.append((gain, src, None))
                terms.append((c.offset, ts))
            linear = self.interpolation == "linear"
            sloped = [i for i, c in enumerate(conns) if linear and c.within_step == "slope" and target.can_interpolate]
            averaged = [i for i, c in enumerate(conns) if linear and c.within_step == "mean"]
            self.targets.append((_Target(target, conns, [target.vr(_split(c.target)[1]) for c in conns], terms,
                                         sloped, averaged), [r for r, _ in reads]))
        self.n_interface = sum(len(t.conns) for t, _ in self.targets)
        self.interface_names = [c.target for t, _ in self.targets for c in t.conns]
        self.record_reads = []
        for f in self.slaves:
            refs = [ref for ref in self.record if _split(ref)[0] == f]
            if refs:
                self.record_reads.append((refs, _Read(self.slaves[f], [self.slaves[f].vr(_split(r)[1]) for r in refs])))
        self.limit_reads = []
        for f in self.slaves:
            refs = [ref for ref in self.limits if _split(ref)[0] == f]
            if refs:
                self.limit_reads.append((refs, [self.limits[r] for r in refs],
                                         _Read(self.slaves[f], [self.slaves[f].vr(_split(r)[1]) for r in refs])))
        if self.coupling == "implicit":
            for s in self.slaves.values():
                if not s.can_save_state:
                    raise CoSimulationError(f"{s.spec.name}: the implicit coupling needs canGetAndSetFMUstate")
            if self.jacobian != "iqn":
                self._build_jacobian()

    def _build_jacobian(self):
        """What the Newton update needs: per FMU, the outputs that feed connections and its
        connected inputs (value references, arrays for fmi2GetDirectionalDerivative), and how
        the loop Jacobian ∂S/∂u (S: the interface values formed from the outputs, u: the
        interface values set) is assembled from the FMUs' feedthrough blocks and the gains."""
        for s in self.slaves.values():
            if not s.provides_directional_derivative:
                raise CoSimulationError(f"{s.spec.name}: jacobian {self.jacobian!r} needs "
                                        "providesDirectionalDerivative (fmi2GetDirectionalDerivative)")
        inputs: dict[str, list] = {}   # fmu -> [(interface index, vr)]
        outputs: dict[str, list] = {}  # fmu -> [vr]
        n = 0
        for target, reads in self.targets:
            for i in range(len(target.conns)):
                inputs.setdefault(target.slave.spec.name, []).append((n + i, target.vrs[i]))
            for r in reads:
                vrs = outputs.setdefault(r.slave.spec.name, [])
                for vr in r.vrs:
                    if vr not in vrs:
                        vrs.append(vr)
            n += len(target.conns)
        self.jacobian_blocks = []
        for name, outs in outputs.items():
            ins = inputs.get(name, [])
            if not ins:
                continue  # no connected input: its outputs do not depend on the interface
            slave = self.slaves[name]
            self.jacobian_blocks.append((
                name, slave, (fmi2ValueReference * len(outs))(*outs),
                (fmi2ValueReference * len(ins))(*[vr for _, vr in ins]),
                (fmi2Real * len(ins))(), (fmi2Real * len(outs))(),
                np.zeros((len(outs), len(ins))), np.asarray([i for i, _ in ins], dtype=int),
                {vr: row for row, vr in enumerate(outs)}))
        self._build_step_response(inputs, outputs)
        by_name = {b[0]: b for b in self.jacobian_blocks}
        self._response = {name: (matrix, cols) for name, matrix, cols in self.step_response}
        #: (interface row, gain, block, block row) for every term fed by an FMU output
        self.jacobian_terms = []
        n = 0
        for target, reads in self.targets:
            for i, (_, ts) in enumerate(target.terms):
                for gain, k, pos in ts:
                    if pos is None:
                        continue
                    r = reads[k]
                    block = by_name.get(r.slave.spec.name)
                    if block is not None:
                        self.jacobian_terms.append((n + i, gain, block, block[8][r.vrs[pos]]))
            n += len(target.conns)

    def _build_step_response(self, inputs: dict, outputs: dict):
        """jacobian = "fmu": the part of ∂S/∂u the feedthrough misses — how an FMU's outputs at
        t + H respond, through its state, to the end values of the inputs it is stepped towards
        ("slope": ∂x(t+H)/∂u_end = E02/H, "mean": E01/2, the blocks of exp(H [[A, B, 0], [0, 0, I],
        [0, 0, 0]]) that map the input and its slope onto the state). A, B and C = ∂outputs/∂states
        come from the FMU's Model Exchange interface (fmi2GetDirectionalDerivative), linearized
        once at its start values: exact for a linear FMU (AirfoilSection), an approximation the
        secant correction completes otherwise. FMUs without Model Exchange directional
        derivatives, or whose stepped inputs all enter held, get none."""
        from scipy.linalg import expm

        self.step_response = []  # (interface rows' block name, matrix outputs × inputs)
        if self.jacobian != "fmu":
            return
        n = 0
        stepped: dict[str, list] = {}
        for target, _ in self.targets:
            for i in target.sloped:
                stepped.setdefault(target.slave.spec.name, []).append((n + i, target.vrs[i], "slope"))
            for i in target.averaged:
                if i not in target.signal_only:
                    stepped.setdefault(target.slave.spec.name, []).append((n + i, target.vrs[i], "mean"))
            n += len(target.conns)
        for name, entries in stepped.items():
            slave = self.slaves[name]
            outs = outputs.get(name)
            me = slave.md.modelExchange
            if not outs or me is None or not me.providesDirectionalDerivative or not slave.md.derivatives:
                continue
            from ..flutter import ModelExchangeInstance

            try:
                inst = ModelExchangeInstance(slave.package, slave.spec.parameters)
            except Exception:
                continue  # (a parameter its ME interface refuses): no step response
            try:
                der = [v.valueReference for v in inst.derivatives]
                states = [v.valueReference for v in inst.states]
                ins = [vr for _, vr, _ in entries]
                J = inst.jacobian(der + list(outs), states + ins)
            finally:
                inst.free()
            nx, m = len(states), len(ins)
            A, B, C = J[:nx, :nx], J[:nx, nx:], J[nx:, :nx]
            M = np.zeros((nx + 2 * m, nx + 2 * m))
            M[:nx, :nx], M[:nx, nx:nx + m], M[nx:nx + m, nx + m:] = A, B, np.eye(m)
            E = expm(M * self.step)
            dx = np.column_stack([E[:nx, nx + m + j] / self.step if kind == "slope" else 0.5 * E[:nx, nx + j]
                                  for j, (_, _, kind) in enumerate(entries)])
            self.step_response.append((name, C @ dx, np.asarray([i for i, _, _ in entries], dtype=int)))

    def loop_jacobian(self) -> np.ndarray:
        """∂S/∂u at the current communication point (the inputs as set): each FMU's direct
        feedthrough ∂outputs/∂inputs from fmi2GetDirectionalDerivative, through the connections."""
        J = np.zeros((self.n_interface, self.n_interface))
        for _, slave, outs, ins, seed, out, matrix, _, _ in self.jacobian_blocks:
            slave.feedthrough(outs, ins, seed, out, matrix)
        for row, gain, block, block_row in self.jacobian_terms:
            J[row, block[7]] += gain * block[6][block_row]
            response = self._response.get(block[0])
            if response is not None:
                J[row, response[1]] += gain * response[0][block_row]
        return J

    def _set_all(self, t: float, values: np.ndarray):
        """Sets every connected input to `values` (flat, as `_sweep` returns them)."""
        n = 0
        for target, _ in self.targets:
            vals = target.values
            for i in range(len(target.conns)):
                vals[i] = values[n + i]
            n += len(target.conns)
            target.slave.set(target.vrs, vals)

    def _evaluate(self, t: float) -> np.ndarray:
        """S: the interface values formed from the outputs as they are now (nothing set)."""
        out = np.empty(self.n_interface)
        n = 0
        for target, reads in self.targets:
            for r in reads:
                r.slave.get(r.vrs, r.values)
            for i, (offset, ts) in enumerate(target.terms):
                x = offset
                for gain, k, pos in ts:
                    x += gain * (reads[k].values[pos] if pos is not None else k(t))
                if not math.isfinite(x):
                    raise _Diverged(f"{target.conns[i].target} = {x} at t = {t:.6g} s (not finite)")
                out[n] = x
                n += 1
        return out

    def _initialize(self) -> np.ndarray:
        for spec in self.specs:
            s = self.slaves[spec.name]
            s.fmu.setupExperiment(startTime=self.start_time)
            for k, v in spec.parameters.items():
                s.set_parameter(k, v)
            s.fmu.enterInitializationMode()
        # The interface at the start time: sweep until it stops changing (algebraic loops).
        values = self._sweep(self.start_time)
        self.peaks = np.abs(values)
        sweeps = 1
        for sweeps in range(2, 101):
            again = self._sweep(self.start_time)
            self._update_peaks(again)
            change = self._change(values, again)
            values = again
            if change <= 0.1 * self.tolerance:
                break
        self.initial_sweeps = sweeps
        for spec in self.specs:
            self.slaves[spec.name].fmu.exitInitializationMode()
        # Outputs after initialization can differ (an FMU may reset on exit): one more sweep.
        return self._sweep(self.start_time)

    # ------------------------------------------------------------------ exchange

    def _sweep(self, t: float) -> np.ndarray:
        """Sets every connected input in sweep order from the outputs as they are at that
        moment; returns the interface values set (flat)."""
        out = np.empty(self.n_interface)
        n = 0
        for target, reads in self.targets:
            for r in reads:
                r.slave.get(r.vrs, r.values)
            vals = target.values
            for i, (offset, ts) in enumerate(target.terms):
                x = offset
                for gain, k, pos in ts:
                    x += gain * (reads[k].values[pos] if pos is not None else k(t))
                if not math.isfinite(x):
                    raise _Diverged(f"{target.conns[i].target} = {x} at t = {t:.6g} s (not finite)")
                vals[i] = x
                out[n] = x
                n += 1
            target.slave.set(target.vrs, vals)
        return out

    def _prepare_step(self, t: float, start: np.ndarray, end: np.ndarray):
        """The inputs for the step from t: slopes (end − start)/H for the "slope" connections
        (fmi2SetRealInputDerivatives), the means (start + end)/2 for the "mean" ones."""
        n = 0
        for target, _ in self.targets:
            if target.sloped:
                for j, i in enumerate(target.sloped):
                    target.derivative_values[j] = (end[n + i] - start[n + i]) / self.step
                target.slave.set_derivatives(target.derivative_vrs, target.derivative_orders, target.derivative_values)
            if target.averaged:
                for j, i in enumerate(target.averaged):
                    if i in target.signal_only:
                        target.mean_values[j] = 0.5 * (start[n + i] + target.signal_value(i, t + self.step))
                    else:
                        target.mean_values[j] = 0.5 * (start[n + i] + end[n + i])
                target.slave.set(target.mean_vrs, target.mean_values)
            n += len(target.conns)

    def _scales(self, values: np.ndarray) -> np.ndarray:
        """Per interface value: its magnitude, but at least 1e-3 of its peak so far (so that a
        value passing through zero is judged against its size), 1 where both are 0."""
        s = np.maximum(np.abs(values), 1e-3 * self.peaks)
        s[s == 0] = 1.0
        return s

    def _change(self, a: np.ndarray, b: np.ndarray) -> float:
        """Largest relative change between two interface vectors (see `_scales`)."""
        return float(np.max(np.abs(b - a) / self._scales(b))) if len(b) else 0.0

    def _update_peaks(self, values: np.ndarray):
        np.maximum(self.peaks, np.abs(values), out=self.peaks)

    def _record(self, t: float, rows: dict):
        got = []
        for refs, r in self.record_reads:
            r.slave.get(r.vrs, r.values)
            got.append((refs, list(r.values)))
        rows["time"].append(t)
        for refs, vals in got:
            for ref, x in zip(refs, vals):
                rows[ref].append(x)

    def _check_limits(self, t: float):
        for refs, bounds, r in self.limit_reads:
            r.slave.get(r.vrs, r.values)
            for ref, bound, x in zip(refs, bounds, r.values):
                if not math.isfinite(x):
                    raise _Diverged(f"{ref} = {x} at t = {t:.6g} s (not finite)")
                if abs(x) > bound:
                    raise _Diverged(f"|{ref}| = {abs(x):.6g} exceeds its bound {bound:g} at t = {t:.6g} s")

    # ------------------------------------------------------------------ stepping

    def _step_all(self, t: float):
        for name in self.order:
            self.slaves[name].do_step(t, self.step)

    def _explicit_step(self, t: float, u_now: np.ndarray, u_before: np.ndarray | None):
        if u_before is not None:
            # Extrapolation of the end values from the last two communication points.
            self._prepare_step(t, u_now, 2 * u_now - u_before)
        self._step_all(t)
        self.sweeps += 1
        return self._sweep(t + self.step), 1, 0.0

    def _solve_loop(self, t: float, values: np.ndarray) -> tuple[np.ndarray, int]:
        """Sweeps at one communication point, from the interface `values` just set, until no
        value changes by more than the tolerance (algebraic loops through direct
        feedthrough), at most `max_iterations` sweeps. Setting inputs and reading outputs
        repeatedly at one communication point is what FMI 2.0 allows for exactly this."""
        sweeps = 0
        for sweeps in range(1, self.max_iterations + 1):
            again = self._sweep(t)
            change = self._change(values, again)
            values = again
            if change <= self.tolerance:
                break
        return values, sweeps

    def _feedback(self) -> np.ndarray:
        """Indices of the interface values whose end value enters a step: the "slope" and
        "mean" connections (except those fed by signals only, whose end value is exact)."""
        idx, n = [], 0
        for target, _ in self.targets:
            idx += [n + i for i in sorted(set(target.sloped) | (set(target.averaged) - set(target.signal_only)))]
            n += len(target.conns)
        return np.asarray(idx, dtype=int)

    def _implicit_step(self, t: float, u_now: np.ndarray, u_before: np.ndarray | None):
        """Iteration on the interface values at t + H. Each iteration restores the states,
        steps with the inputs formed from the current guess of the end values (the "slope" and
        "mean" connections: the only end values that enter a step), and exchanges at t + H. The guess is
        updated by the interface quasi-Newton method IQN-ILS (Degroote et al. 2009: a least-
        squares Jacobian of the residual from the iterations so far; for a linear interface
        of n values it is exact after n + 1 iterations), starting from plain fixed-point
        iteration. When those values agree with the exchanged ones to the tolerance, sweeps at t + H settle the remaining values (the algebraic loop closes
        through the same iteration: direct-feedthrough outputs see the guessed end inputs).
        With nothing interpolated (hold) one step and the sweeps suffice."""
        saved = {name: s.fmu.getFMUstate() for name, s in self.slaves.items()}
        try:
            fb = self.feedback
            # Predictor for the end values: linear extrapolation (hold at the first step).
            guess = u_now.copy() if u_before is None else 2 * u_now - u_before
            scales = self._scales(u_now)[fb]
            x = guess[fb] / scales
            xs_tilde, residuals, history = [], [], []
            change = math.inf
            for k in range(1, self.max_iterations + 1):
                if k > 1:
                    for name, s in self.slaves.items():
                        s.fmu.setFMUstate(saved[name])
                guess[fb] = x * scales
                self._prepare_step(t, u_now, guess)
                self._step_all(t)
                end = self._sweep(t + self.step)
                self.sweeps += 1
                x_tilde = end[fb] / scales
                residual = x_tilde - x
                change = float(np.max(np.abs(residual))) if len(fb) else 0.0
                history.append(change)
                stagnated = k >= 6 and change > 0.5 * min(history[-4:-1])
                if change <= self.tolerance or stagnated:
                    # A stagnated iteration (the FMUs' steps need not be smooth in their inputs:
                    # a substep count or a stall switch can change with them) ends here; the
                    # step counts as unconverged and its residual is reported.
                    # Settle the values that do not enter the step (and loops among them).
                    settled, sweeps = self._solve_loop(t + self.step, end)
                    self.sweeps += sweeps
                    return settled, (-k if stagnated else k), max(change, self._change(end, settled))
                if residuals:
                    d_r = np.stack([residual - r for r in residuals], axis=1)
                    d_x = np.stack([x_tilde - xt for xt in xs_tilde], axis=1)
                    # Least squares by the normal equations (small: one column per iteration),
                    # regularized against nearly dependent columns.
                    gram = d_r.T @ d_r
                    gram[np.diag_indices_from(gram)] += 1e-14 * np.trace(gram) + 1e-300
                    c = np.linalg.solve(gram, -(d_r.T @ residual))
                    step = d_x @ c + residual
                else:
                    step = residual
                xs_tilde.append(x_tilde)
                residuals.append(residual)
                x = x + step
            return end, -self.max_iterations, change
        finally:
            for name, s in self.slaves.items():
                try:
                    s.fmu.freeFMUstate(saved[name])
                except Exception:
                    pass

    def _newton_step(self, t: float, u_now: np.ndarray, u_before: np.ndarray | None):
        """The implicit step with Newton's method on the whole interface at t + H: the residual
        R(u) = S(u) − u, where the FMUs step from t with the inputs formed from the guess u (its
        "slope"/"mean" values) and S(u) are the interface values formed from their outputs at
        t + H with every input set to u; its Jacobian ∂S/∂u − I is assembled from the FMUs'
        feedthrough (`loop_jacobian`, recomputed at every iterate). The feedthrough does not
        contain how an FMU's state at t + H responds to the end values it was stepped
        towards (FMI 2.0 has no derivative of fmi2DoStep); with jacobian = "fmu" that part is
        corrected by the least-squares multi-secant update of the inverse Jacobian from the
        iterations so far (IQN-ILS with the FMU Jacobian instead of −I as its start), with
        "fmu-plain" it is left out. Converged (every value to the tolerance), sweeps at t + H
        settle the values as in `_implicit_step`."""
        saved = {name: s.fmu.getFMUstate() for name, s in self.slaves.items()}
        try:
            guess = u_now.copy() if u_before is None else 2 * u_now - u_before
            scales = self._scales(u_now)
            x = guess / scales
            xs, residuals, history = [], [], []
            change = math.inf
            eye = np.eye(self.n_interface)
            for k in range(1, self.max_iterations + 1):
                if k > 1:
                    for name, s in self.slaves.items():
                        s.fmu.setFMUstate(saved[name])
                u = x * scales
                self._prepare_step(t, u_now, u)
                self._step_all(t)
                self._set_all(t + self.step, u)
                end = self._evaluate(t + self.step)
                self.sweeps += 1
                residual = end / scales - x
                change = float(np.max(np.abs(residual))) if len(residual) else 0.0
                history.append(change)
                stagnated = k >= 6 and change > 0.5 * min(history[-4:-1])
                if change <= self.tolerance or stagnated:
                    settled, sweeps = self._solve_loop(t + self.step, end)
                    self.sweeps += sweeps
                    return settled, (-k if stagnated else k), max(change, self._change(end, settled))
                jr = self.loop_jacobian() * (scales[None, :] / scales[:, None]) - eye
                step = -np.linalg.solve(jr, residual)
                if self.jacobian == "fmu" and residuals:
                    d_r = np.stack([residual - r for r in residuals], axis=1)
                    d_x = np.stack([x - xo for xo in xs], axis=1)
                    gram = d_r.T @ d_r
                    gram[np.diag_indices_from(gram)] += 1e-14 * np.trace(gram) + 1e-300
                    c = np.linalg.solve(gram, d_r.T @ residual)
                    step -= (d_x - np.linalg.solve(jr, d_r)) @ c
                xs.append(x)
                residuals.append(residual)
                x = x + step
            return end, -self.max_iterations, change
        finally:
            for name, s in self.slaves.items():
                try:
                    s.fmu.freeFMUstate(saved[name])
                except Exception:
                    pass

    def run(self, stop_time: float, progress: Callable[[int], None] | None = None,
            progress_every: int = 100) -> Result:
        """Runs from the start time to `stop_time` (rounded to whole steps).

        A failure of the set-up — an FMU that cannot be instantiated, or that refuses its
        parameters or start values in initialization — raises CoSimulationError: it is never
        reported as a divergence. `progress(n)`, if given, is called with the number of steps
        done since its last call, every `progress_every` steps and at the end."""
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
        reported = 0
        workdir = tempfile.mkdtemp(prefix="dynstall-cosim-")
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
            except CoSimulationError:
                raise
            except _Diverged as e:
                raise CoSimulationError(f"the start values are not usable: {e}") from None
            except Exception as e:  # refused parameters or start values: a set-up error
                detail = "; ".join(m for s in self.slaves.values() for m in s.messages()[-3:])
                raise CoSimulationError(f"initialization failed: {type(e).__name__}: {e}"
                                        + (f" — {detail}" if detail else "")) from None
            try:
                self._update_peaks(u_now)
                self.feedback = self._feedback()
                self._check_limits(t)
                self._record(t, rows)
                u_before = None
                if self.coupling == "explicit":
                    stepper = self._explicit_step
                else:
                    stepper = self._implicit_step if self.jacobian == "iqn" else self._newton_step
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
                    if progress is not None and (k + 1) % progress_every == 0:
                        progress(k + 1 - reported)
                        reported = k + 1
            except _Diverged as e:
                diverged_at, reason = t, str(e)
            except CoSimulationError:
                raise
            except Exception as e:  # an FMI error, or anything the FMUs refused
                detail = "; ".join(m for s in self.slaves.values() for m in s.messages()[-3:])
                diverged_at, reason = t, f"{type(e).__name__}: {e}" + (f" — {detail}" if detail else "")
        finally:
            for s in getattr(self, "slaves", {}).values():
                s.free()
            shutil.rmtree(workdir, ignore_errors=True)
        if progress is not None and n_steps > reported:
            progress(n_steps - reported)  # a diverged run's remaining steps count as done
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
