"""Fixtures and helpers for the fmpy tests of the packaged DynamicStall FMU.

The FMU under test is target/fmu/DynamicStall.fmu as scripts/build-fmu writes it (the
tests never build it). It is unzipped once per session; every test instantiates
FMU2Slave objects from that folder with a logger that records each message, so tests
can assert on (status, category, text). Motions are given with their exact analytic
rates (`Motion`), and `run_motion` drives an instance through them step by step.
"""

from __future__ import annotations

import math
import os
import pathlib
import re
import zipfile
from ctypes import byref
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy import calloc, free

REPO = pathlib.Path(__file__).resolve().parents[2]
FMU_PATH = REPO / "target" / "fmu" / "DynamicStall.fmu"

FMI2_OK, FMI2_WARNING, FMI2_DISCARD, FMI2_ERROR, FMI2_FATAL = 0, 1, 2, 3, 4
STATUS_NAMES = ["OK", "Warning", "Discard", "Error", "Fatal", "Pending"]

# The log categories of warnings and errors (declared in LogCategories).
STATUS_CATEGORIES = ["logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal"]

# The outputs of SPEC's table, in one fixed order, for whole-output comparisons.
REAL_OUTPUTS = ["CL", "CM", "CD", "lift", "moment", "drag", "alpha_eff", "mach"]


# --------------------------------------------------------------------------- options


def pytest_addoption(parser):
    parser.addoption(
        "--full",
        action="store_true",
        default=False,
        help="run the long tests too (marker 'full'); also DYNAMIC_STALL_FULL=1",
    )


def pytest_configure(config):
    config.addinivalue_line("markers", "full: long test, run by scripts/test --full")


def full_run(config) -> bool:
    return bool(config.getoption("--full")) or os.environ.get("DYNAMIC_STALL_FULL") == "1"


def pytest_collection_modifyitems(config, items):
    if full_run(config):
        return
    skip = pytest.mark.skip(reason="long test: run with scripts/test --full")
    for item in items:
        if "full" in item.keywords:
            item.add_marker(skip)


# --------------------------------------------------------------------------- logger

# fmpy's native logger proxy (fmpy.logging.addLoggerProxy) formats the printf-style
# message and keeps ONE Python logger per process. So every instance made here shares
# one dispatching logger that files each message under its instance name.
_collectors: dict[str, list[tuple[int, str, str]]] = {}


def _dispatch_log(component_environment, instance_name, status, category, message):
    name = instance_name.decode("utf-8", "replace") if instance_name else ""
    text = message.decode("utf-8", "replace") if message else ""
    cat = category.decode("utf-8", "replace") if category else ""
    sink = _collectors.get(name)
    if sink is None:
        print(f"[{STATUS_NAMES[status] if 0 <= status < 6 else status}] {name}: {text}")
    else:
        sink.append((status, cat, text))


_LOGGER = fmi2CallbackLoggerTYPE(_dispatch_log)
_ALLOCATE = fmi2CallbackAllocateMemoryTYPE(calloc)
_FREE = fmi2CallbackFreeMemoryTYPE(free)


def make_callbacks() -> fmi2CallbackFunctions:
    """Callbacks whose logger files messages by instance name (see `_collectors`)."""
    callbacks = fmi2CallbackFunctions()
    callbacks.logger = _LOGGER
    callbacks.allocateMemory = _ALLOCATE
    callbacks.freeMemory = _FREE
    try:
        from fmpy.logging import addLoggerProxy

        addLoggerProxy(byref(callbacks))
    except Exception:  # no native proxy: the raw message still arrives
        pass
    return callbacks


_instance_counter = 0


def unique_name(prefix: str = "ds") -> str:
    global _instance_counter
    _instance_counter += 1
    return f"{prefix}{_instance_counter}"


# --------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="session")
def fmu_path() -> pathlib.Path:
    if not FMU_PATH.is_file():
        pytest.exit(
            f"{FMU_PATH} not found: build it first with scripts/build-fmu "
            "(scripts/test does this)",
            returncode=2,
        )
    return FMU_PATH


@pytest.fixture(scope="session")
def model_description(fmu_path):
    return read_model_description(str(fmu_path))


@pytest.fixture(scope="session")
def unzip_dir(fmu_path, tmp_path_factory) -> pathlib.Path:
    target = tmp_path_factory.mktemp("DynamicStall_unzipped")
    extract(str(fmu_path), str(target))
    return target


@pytest.fixture(scope="session")
def variables(model_description):
    return {v.name: v for v in model_description.modelVariables}


@pytest.fixture()
def new_instance(unzip_dir, model_description):
    """Factory: new_instance(params=None, name=None, initialize=True) -> Instance.

    Every instance made is terminated and freed after the test."""
    made: list[Instance] = []

    def factory(params: dict | None = None, name: str | None = None, initialize: bool = True,
                start_inputs: dict | None = None, logging_on: bool = True) -> Instance:
        inst = Instance(unzip_dir, model_description, name=name, logging_on=logging_on)
        made.append(inst)
        if initialize:
            inst.initialize(params or {}, start_inputs or {})
        return inst

    yield factory
    for inst in made:
        inst.free()


# --------------------------------------------------------------------------- instance


class Instance:
    """One FMU2Slave with a message collector and typed get/set by variable name."""

    def __init__(self, unzip_dir, model_description, name=None, logging_on=True):
        self.md = model_description
        self.vars = {v.name: v for v in model_description.modelVariables}
        self.name = name or unique_name()
        self.messages: list[tuple[int, str, str]] = []
        _collectors[self.name] = self.messages
        self.fmu = FMU2Slave(
            guid=model_description.guid,
            unzipDirectory=str(unzip_dir),
            modelIdentifier=model_description.coSimulation.modelIdentifier,
            instanceName=self.name,
        )
        self.callbacks = make_callbacks()
        self.fmu.instantiate(callbacks=self.callbacks, loggingOn=logging_on)
        if logging_on:  # the status categories only: logAll would log every call
            self.fmu.setDebugLogging(False, [])
            self.fmu.setDebugLogging(True, STATUS_CATEGORIES)
        self.time = 0.0
        self._freed = False

    # -- life cycle
    def initialize(self, params: dict, start_inputs: dict | None = None, start_time=0.0):
        self.fmu.setupExperiment(startTime=start_time)
        self.set_many(params)  # fixed parameters: before initialization mode ends
        self.fmu.enterInitializationMode()
        self.set_many(start_inputs or {})
        self.fmu.exitInitializationMode()
        self.time = start_time

    def free(self):
        if self._freed:
            return
        self._freed = True
        try:
            self.fmu.terminate()
        except Exception:
            pass
        try:
            self.fmu.freeInstance()
        finally:
            _collectors.pop(self.name, None)

    # -- values
    def vr(self, name: str) -> int:
        return self.vars[name].valueReference

    def set(self, name: str, value):
        v = self.vars[name]
        if v.type == "Real":
            self.fmu.setReal([v.valueReference], [float(value)])
        elif v.type in ("Integer", "Enumeration"):
            if isinstance(value, str):
                value = enum_value(v, value)
            self.fmu.setInteger([v.valueReference], [int(value)])
        elif v.type == "Boolean":
            self.fmu.setBoolean([v.valueReference], [bool(value)])
        elif v.type == "String":
            self.fmu.setString([v.valueReference], [value])
        else:
            raise TypeError(f"{name}: type {v.type}")

    def set_many(self, values: dict):
        for name, value in values.items():
            self.set(name, value)

    def get(self, name: str):
        v = self.vars[name]
        if v.type == "Real":
            return self.fmu.getReal([v.valueReference])[0]
        if v.type in ("Integer", "Enumeration"):
            return self.fmu.getInteger([v.valueReference])[0]
        if v.type == "Boolean":
            return bool(self.fmu.getBoolean([v.valueReference])[0])
        if v.type == "String":
            return self.fmu.getString([v.valueReference])[0]
        raise TypeError(f"{name}: type {v.type}")

    def get_reals(self, names: Sequence[str]) -> list[float]:
        return self.fmu.getReal([self.vr(n) for n in names])

    def outputs(self) -> list[float]:
        return self.get_reals(REAL_OUTPUTS)

    def step(self, h: float):
        self.fmu.doStep(self.time, h)
        self.time = self.time + h

    # -- messages
    def clear_messages(self):
        self.messages.clear()

    def texts(self, min_status: int = 0) -> list[str]:
        return [t for s, _, t in self.messages if s >= min_status]


def enum_value(variable, item_name: str) -> int:
    for item in variable.declaredType.items:
        if item.name == item_name:
            return int(item.value)
    raise KeyError(f"{variable.name}: no enumeration item {item_name!r}")


def status_of(call: Callable[[], object]) -> int:
    """The fmi2Status of a raw fmpy call `fmu.fmi2X(...)`: its return value, or the
    status of the FMICallException fmpy raises above fmi2Warning."""
    try:
        result = call()
    except FMICallException as e:
        return e.status
    return int(result) if result is not None else FMI2_OK


# --------------------------------------------------------------------------- motions


@dataclass
class Motion:
    """Inputs as functions of time with exact analytic rates (SI units, rad, m, m/s)."""

    pitch: Callable[[float], float] = lambda t: 0.0
    pitch_rate: Callable[[float], float] = lambda t: 0.0
    pitch_acceleration: Callable[[float], float] = lambda t: 0.0
    plunge: Callable[[float], float] = lambda t: 0.0
    plunge_velocity: Callable[[float], float] = lambda t: 0.0
    plunge_acceleration: Callable[[float], float] = lambda t: 0.0
    velocity: Callable[[float], float] = lambda t: 99.0
    velocity_rate: Callable[[float], float] = lambda t: 0.0
    omega: float = 0.0  # the fundamental angular frequency, rad/s (for fits)

    VALUE_INPUTS = ("pitch", "plunge", "velocity")
    RATE_INPUTS = ("pitch_rate", "pitch_acceleration", "plunge_velocity",
                   "plunge_acceleration", "velocity_rate")

    def values(self, t: float, with_rates: bool = True) -> dict[str, float]:
        names = self.VALUE_INPUTS + (self.RATE_INPUTS if with_rates else ())
        return {n: getattr(self, n)(t) for n in names}


def combine(pitch: Motion | None = None, plunge: Motion | None = None,
            velocity: Motion | None = None) -> Motion:
    """One motion from the pitch part of `pitch`, the plunge part of `plunge` and the
    velocity part of `velocity` (each optional: zero pitch/plunge, V = 99 m/s)."""
    p, h, v = pitch or Motion(), plunge or Motion(), velocity or Motion()
    return Motion(
        pitch=p.pitch, pitch_rate=p.pitch_rate, pitch_acceleration=p.pitch_acceleration,
        plunge=h.plunge, plunge_velocity=h.plunge_velocity,
        plunge_acceleration=h.plunge_acceleration,
        velocity=v.velocity, velocity_rate=v.velocity_rate,
        omega=p.omega or h.omega or v.omega,
    )


def harmonic_pitch(mean_rad: float, amplitude_rad: float, omega: float,
                   velocity: float = 99.0, phase: float = 0.0) -> Motion:
    """θ = mean + amplitude·cos(ωt + phase)."""
    return Motion(
        pitch=lambda t: mean_rad + amplitude_rad * math.cos(omega * t + phase),
        pitch_rate=lambda t: -amplitude_rad * omega * math.sin(omega * t + phase),
        pitch_acceleration=lambda t: -amplitude_rad * omega**2 * math.cos(omega * t + phase),
        velocity=lambda t: velocity,
        omega=omega,
    )


def harmonic_plunge(amplitude_m: float, omega: float, velocity: float = 99.0,
                    phase: float = 0.0) -> Motion:
    """h = amplitude·sin(ωt + phase), positive down."""
    return Motion(
        plunge=lambda t: amplitude_m * math.sin(omega * t + phase),
        plunge_velocity=lambda t: amplitude_m * omega * math.cos(omega * t + phase),
        plunge_acceleration=lambda t: -amplitude_m * omega**2 * math.sin(omega * t + phase),
        velocity=lambda t: velocity,
        omega=omega,
    )


def pulsating_velocity(mean: float, relative_amplitude: float, omega: float,
                       phase: float = 0.0) -> Motion:
    """V = mean·(1 + relative_amplitude·cos(ωt + phase))."""
    return Motion(
        velocity=lambda t: mean * (1.0 + relative_amplitude * math.cos(omega * t + phase)),
        velocity_rate=lambda t: -mean * relative_amplitude * omega * math.sin(omega * t + phase),
        omega=omega,
    )


@dataclass
class Run:
    time: np.ndarray
    data: dict[str, np.ndarray] = field(default_factory=dict)

    def __getitem__(self, name: str) -> np.ndarray:
        return self.data[name]


def run_motion(inst: Instance, motion: Motion, step: float | Sequence[float], n_steps: int | None = None,
               outputs: Sequence[str] = REAL_OUTPUTS, with_rates: bool = True,
               host_derivatives: Sequence[int] = (), before_step=None) -> Run:
    """Drives `inst` through `motion` from its current time t0.

    The grid: t_k = t0 + k·step for k = 0…n_steps, or, when `step` is a sequence of
    step sizes, t_{k+1} = t_k + step[k]. At each point: set the inputs of t_k (values,
    and the rate inputs when `with_rates`), optionally the host derivatives of pitch,
    plunge and velocity of the given orders (fmi2SetRealInputDerivatives), read the
    outputs (they belong to t_k and the inputs just set), call `before_step(inst, k, t)`
    if given, then fmi2DoStep(t_k, h_k). Returns the outputs at every t_k."""
    t0 = inst.time
    if isinstance(step, (int, float)):
        assert n_steps is not None
        times = t0 + step * np.arange(n_steps + 1)
    else:
        times = t0 + np.concatenate([[0.0], np.cumsum(np.asarray(step, dtype=float))])
    names = list(outputs)
    vrs = [inst.vr(n) for n in names]
    rows = np.empty((len(times), len(names)))
    for k, t in enumerate(times):
        t = float(t)
        values = motion.values(t, with_rates)
        inst.fmu.setReal([inst.vr(n) for n in values], list(values.values()))
        if host_derivatives:
            set_host_derivatives(inst, motion, t, host_derivatives)
        rows[k] = inst.fmu.getReal(vrs)
        if k + 1 < len(times):
            if before_step is not None:
                before_step(inst, k, t)
            inst.fmu.doStep(t, float(times[k + 1]) - t)
            inst.time = float(times[k + 1])
    return Run(times, {n: rows[:, i] for i, n in enumerate(names)})


_DERIVATIVES = {
    "pitch": ("pitch_rate", "pitch_acceleration"),
    "plunge": ("plunge_velocity", "plunge_acceleration"),
    "velocity": ("velocity_rate", None),
}


def set_host_derivatives(inst: Instance, motion: Motion, t: float, orders: Sequence[int]):
    vrs, ords, vals = [], [], []
    for name, (first, second) in _DERIVATIVES.items():
        for order in orders:
            fn_name = first if order == 1 else second
            if fn_name is None:
                continue
            vrs.append(inst.vr(name))
            ords.append(order)
            vals.append(getattr(motion, fn_name)(t))
    inst.fmu.setRealInputDerivatives(vrs, ords, vals)


# --------------------------------------------------------------------------- analysis


def fit_harmonics(t: np.ndarray, y: np.ndarray, omega: float, n_harmonics: int = 1):
    """Least-squares fit y ≈ c0 + Σ_n Re(c_n e^{i n ω t}); returns [c0, c1, …] complex
    (amplitude |c_n|, phase arg c_n) and the rms residual."""
    columns = [np.ones_like(t)]
    for n in range(1, n_harmonics + 1):
        columns += [np.cos(n * omega * t), -np.sin(n * omega * t)]
    a = np.column_stack(columns)
    coef, *_ = np.linalg.lstsq(a, y, rcond=None)
    fitted = a @ coef
    harmonics = [complex(coef[0], 0.0)] + [
        complex(coef[2 * n - 1], coef[2 * n]) for n in range(1, n_harmonics + 1)
    ]
    return harmonics, float(np.sqrt(np.mean((y - fitted) ** 2)))


def archive_names(fmu_path) -> list[str]:
    with zipfile.ZipFile(fmu_path) as z:
        return [i.filename for i in z.infolist() if not i.is_dir()]


# --------------------------------------------------------------------------- raw calls
# fmpy's convenience methods raise above fmi2Warning and drop the status otherwise;
# these return the exact fmi2Status of one call.


def raw_set_real(inst: Instance, vr: int, value: float) -> int:
    from ctypes import c_double, c_uint

    return status_of(lambda: inst.fmu.fmi2SetReal(
        inst.fmu.component, (c_uint * 1)(vr), 1, (c_double * 1)(value)))


def raw_set_integer(inst: Instance, vr: int, value: int) -> int:
    from ctypes import c_int, c_uint

    return status_of(lambda: inst.fmu.fmi2SetInteger(
        inst.fmu.component, (c_uint * 1)(vr), 1, (c_int * 1)(value)))


def raw_set_boolean(inst: Instance, vr: int, value: bool) -> int:
    from ctypes import c_int, c_uint

    return status_of(lambda: inst.fmu.fmi2SetBoolean(
        inst.fmu.component, (c_uint * 1)(vr), 1, (c_int * 1)(1 if value else 0)))


def raw_set_string(inst: Instance, vr: int, value: str) -> int:
    from ctypes import c_char_p, c_uint

    return status_of(lambda: inst.fmu.fmi2SetString(
        inst.fmu.component, (c_uint * 1)(vr), 1, (c_char_p * 1)(value.encode())))


def raw_get(inst: Instance, kind: str, vrs: Sequence[int]) -> int:
    """Status of fmi2Get<kind> for these value references (values discarded)."""
    from ctypes import c_char_p, c_double, c_int, c_uint

    ctype = {"Real": c_double, "Integer": c_int, "Boolean": c_int, "String": c_char_p}[kind]
    n = len(vrs)
    fn = getattr(inst.fmu, f"fmi2Get{kind}")
    return status_of(lambda: fn(inst.fmu.component, (c_uint * n)(*vrs), n, (ctype * n)()))


def raw_do_step(inst: Instance, t: float, h: float) -> int:
    return status_of(lambda: inst.fmu.fmi2DoStep(inst.fmu.component, t, h, 1))


@dataclass(frozen=True)
class Approx:
    """A logged-number needle that matches within a relative tolerance."""

    value: float
    rel: float = 1e-3


_NUMBER = re.compile(
    r"(?<![A-Za-z0-9_.])[-+]?(?:(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|inf(?:inity)?|nan)(?![A-Za-z0-9_])",
    re.IGNORECASE,
)


def numbers_in(text: str) -> list[float]:
    """Every number written in `text` (not the digits inside words such as fmi2SetReal)."""
    return [float(m.group(0)) for m in _NUMBER.finditer(text)]


def _matches(needle, text: str) -> bool:
    if isinstance(needle, tuple):
        return any(_matches(n, text) for n in needle)
    if isinstance(needle, str):
        return needle.lower() in text.lower()
    if isinstance(needle, bool):
        return str(needle).lower() in text.lower() or _matches(int(needle), text)
    if isinstance(needle, Approx):
        return any(math.isfinite(x) and abs(x - needle.value) <= needle.rel * abs(needle.value)
                   for x in numbers_in(text))
    if isinstance(needle, (int, float)):
        want = float(needle)
        for x in numbers_in(text):
            if math.isnan(want) and math.isnan(x):
                return True
            if x == want:
                return True
        return False
    raise TypeError(needle)


def logged(inst: Instance, *needles, min_status: int = FMI2_ERROR) -> bool:
    """Whether one message of at least `min_status` contains every needle: a string
    (case-insensitive substring), a number (written as a number in the text, in any
    spelling: 0.3, 3e-1, NaN, -inf), an Approx, or a tuple of alternatives."""
    for status, _, text in inst.messages:
        if status >= min_status and all(_matches(n, text) for n in needles):
            return True
    return False


def messages_text(inst: Instance) -> str:
    return "\n".join(f"  [{STATUS_NAMES[s] if 0 <= s < 6 else s}] {c}: {t}"
                     for s, c, t in inst.messages) or "  (no message)"
