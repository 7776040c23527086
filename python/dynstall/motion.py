"""Prescribed motions with exact analytic rates (`Motion`) and driving an instance through
them step by step (`run_motion`), as the validation cases, the tools and the tests do.
Inputs and rates in SI units (rad, m, m/s); the input names are those of the DynamicStall FMU
(docs/contract.md, "Variables")."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable, Sequence

import numpy as np

from .fmu import REAL_OUTPUTS, Instance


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
