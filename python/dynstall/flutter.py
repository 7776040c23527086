"""`scripts/flutter`: linear stability (flutter) of AirfoilSection + DynamicStall at rest.

The two FMUs are linearized through their Model Exchange interfaces at θ = h = 0, steady V
(velocity_rate = 0, M = V/speed_of_sound): fmi2GetDirectionalDerivative gives the exact
Jacobians ∂(derivatives, lift, moment)/∂(states, inputs) of each FMU (no finite differences),
and the algebraic loop of the added-mass terms (ḧ, ϕ̈ ↔ lift, moment) is solved exactly in
the assembly. The eigenvalues of the coupled state matrix against V give every mode's
frequency and damping ratio (V–g and V–f), and the flutter speed — the lowest V at which a
mode's real part crosses zero — is found by bisection to 0.01 m/s.

Writes DIR/flutter.json ({"model", "cg_offset", "flutter_speed_mps" (null: none in the range),
"flutter_frequency_hz", "speeds_mps", "modes": [{"frequency_hz", "damping_ratio", …}], …})
and DIR/flutter.png (damping ratio and frequency of every mode against V, flutter point
marked). docs/aeroelastic.md, "Flutter boundary", derives the assembly and checks it.

Exit status: 0 done (with or without a flutter speed in the range); 1 the FMUs failed;
2 a bad argument (one line naming it).
"""

from __future__ import annotations

import json
import math
import pathlib
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field

from .cli import ArgumentParser, Progress, fail, prog_name
from .fmu import PAPER_START, event_iteration
from .paths import FMU_DIR, REPO

PROG = prog_name("dynstall-flutter")
MODELS = {"quasi_steady": 1, "petot": 2, "modified": 3}
DEFAULT_SPEEDS = "5:325:1"
BISECTION_TOLERANCE_MPS = 0.01

#: DynamicStall's motion inputs, in the order of the linearization's input vector u
AERO_INPUTS = ["pitch", "pitch_rate", "pitch_acceleration", "plunge", "plunge_velocity", "plunge_acceleration"]
#: AirfoilSection's load inputs
SECTION_INPUTS = ["lift", "moment"]
AERO_OUTPUTS = ["lift", "moment"]

#: Parameters the tool sets itself (--model, --cg-offset, the linearization's conditions) or that
#: cannot change a linearization at rest (initial values): refused by --set.
RESERVED = {
    "aero": {"model": "use --model", "rates": "the linearization gives the rates as inputs (rates = 1)"},
    "section": {"cg_offset": "use --cg-offset",
                "plunge_start": "initial values do not enter a linearization",
                "plunge_velocity_start": "initial values do not enter a linearization",
                "twist_start": "initial values do not enter a linearization",
                "twist_rate_start": "initial values do not enter a linearization"},
}
FMU_IDS = {"aero": "DynamicStall", "section": "AirfoilSection"}


# --------------------------------------------------------------------------- parameters


@dataclass
class Parameter:
    name: str
    type: str          # Real, Integer, Enumeration, Boolean, String
    items: dict = field(default_factory=dict)   # enumeration item name -> value

    def parse(self, text: str):
        """The value of `text` for this parameter; ValueError with the reason."""
        t = text.strip()
        if self.type == "Real":
            try:
                value = float(t)
            except ValueError:
                raise ValueError("not a number") from None
            if not math.isfinite(value):
                raise ValueError("must be finite")
            return value
        if self.type in ("Integer", "Enumeration"):
            if self.type == "Enumeration" and t in self.items:
                return self.items[t]
            try:
                value = int(t)
            except ValueError:
                names = f" (items: {', '.join(self.items)})" if self.items else ""
                raise ValueError(f"not an integer{names}") from None
            if self.type == "Enumeration" and value not in self.items.values():
                raise ValueError(f"not an item (items: {', '.join(f'{k} = {v}' for k, v in self.items.items())})")
            return value
        if self.type == "Boolean":
            low = t.lower()
            if low in ("true", "1"):
                return True
            if low in ("false", "0"):
                return False
            raise ValueError("must be true or false")
        return text


def read_parameters(model_description: pathlib.Path) -> dict[str, Parameter]:
    """The parameters (causality = parameter) of a model description, by name: read from the
    source XML in modelDescription/<ID>/, so arguments are checked before anything is built."""
    root = ET.parse(model_description).getroot()
    types = {}
    for st in root.iter("SimpleType"):
        enum = st.find("Enumeration")
        if enum is not None:
            types[st.get("name")] = {i.get("name"): int(i.get("value")) for i in enum.findall("Item")}
    out = {}
    for sv in root.iter("ScalarVariable"):
        if sv.get("causality") != "parameter":
            continue
        kind = next(iter(sv)).tag
        items = types.get(next(iter(sv)).get("declaredType"), {}) if kind == "Enumeration" else {}
        out[sv.get("name")] = Parameter(sv.get("name"), kind, items)
    return out


def split_sets(parser: ArgumentParser, sets: list[str]):
    """--set NAME=VALUE… → ({section parameter: value}, {aero parameter: value}).

    NAME is `section.NAME`, `aero.NAME` or a bare name: a bare name goes to the FMU that has it;
    one both have (`semichord`, `max_step`) goes to both, so the aerodynamic semichord stays the
    section's. Names and values are checked against modelDescription/<ID>/modelDescription.xml."""
    tables = {who: read_parameters(REPO / "modelDescription" / fmu_id / "modelDescription.xml")
              for who, fmu_id in FMU_IDS.items()}
    chosen = {"section": {}, "aero": {}}
    for item in sets:
        if "=" not in item:
            parser.bad("--set", f"{item!r}: expected NAME=VALUE")
        name, text = item.split("=", 1)
        name = name.strip()
        if "." in name:
            who, bare = name.split(".", 1)
            if who not in tables:
                parser.bad("--set", f"{name}={text}: prefix {who!r} is neither 'section' (AirfoilSection) "
                                    "nor 'aero' (DynamicStall)")
            targets = [who]
        else:
            bare = name
            targets = [who for who in ("section", "aero") if bare in tables[who]]
        if not targets or any(bare not in tables[w] for w in targets):
            where = " or ".join(FMU_IDS[w] for w in (targets or ("section", "aero")))
            parser.bad("--set", f"{name}={text}: {where} has no parameter {bare!r}")
        for who in targets:
            why = RESERVED[who].get(bare)
            if why:
                parser.bad("--set", f"{name}={text}: {FMU_IDS[who]}.{bare} cannot be set here ({why})")
            try:
                chosen[who][bare] = tables[who][bare].parse(text)
            except ValueError as e:
                parser.bad("--set", f"{name}={text}: {e}")
    return chosen["section"], chosen["aero"]


def parse_speeds(parser: ArgumentParser, text: str) -> list[float]:
    parts = text.split(":")
    try:
        start, stop, step = (float(p) for p in parts) if len(parts) == 3 else (None, None, None)
    except ValueError:
        start = None
    if start is None:
        parser.bad("--speeds", f"{text!r}: expected START:STOP:STEP in m/s, e.g. {DEFAULT_SPEEDS}")
    if not all(math.isfinite(v) for v in (start, stop, step)) or start <= 0 or stop <= start or step <= 0:
        parser.bad("--speeds", f"{text}: need 0 < START < STOP and STEP > 0 (m/s)")
    n = int(math.floor((stop - start) / step + 1e-9)) + 1
    if n < 2:
        parser.bad("--speeds", f"{text}: fewer than two speeds")
    if n > 100000:
        parser.bad("--speeds", f"{text}: {n} speeds, at most 100000")
    speeds = [start + i * step for i in range(n)]
    if not math.isclose(speeds[-1], stop, rel_tol=0, abs_tol=1e-9 * max(1.0, stop)):
        speeds.append(stop)
    return speeds


def _source_start(fmu_id: str, name: str) -> float:
    root = ET.parse(REPO / "modelDescription" / fmu_id / "modelDescription.xml").getroot()
    for sv in root.iter("ScalarVariable"):
        if sv.get("name") == name:
            return float(next(iter(sv)).get("start"))
    raise KeyError(name)


def check_physics(parser: ArgumentParser, cg_offset: float, speeds, section_params: dict, aero_params: dict):
    """What the FMUs would refuse, said before anything is built: the section's mass matrix
    must be positive definite (|cg_offset| < √(m Iϕ)/(m 2b)), and M = V/a < 1 at every speed."""
    m = section_params.get("mass", _source_start("AirfoilSection", "mass"))
    inertia = section_params.get("inertia", _source_start("AirfoilSection", "inertia"))
    b = section_params.get("semichord", _source_start("AirfoilSection", "semichord"))
    if m > 0 and inertia > 0 and b > 0:
        limit = math.sqrt(m * inertia) / (m * 2 * b)
        if not abs(cg_offset) < limit:
            parser.bad("--cg-offset", f"{cg_offset:g}: |cg_offset| must be < {limit:.4f} "
                                      "(the section's mass matrix must be positive definite)")
    if aero_params.get("mach_from_velocity", True):
        a = aero_params.get("speed_of_sound", _source_start("DynamicStall", "speed_of_sound"))
        if a > 0 and not speeds[-1] < a:
            parser.bad("--speeds", f"{speeds[-1]:g} m/s: every speed must be below speed_of_sound = {a:g} m/s "
                                   "(M = V/a < 1)")


# --------------------------------------------------------------------------- one FMU in ME


class ParameterRefused(RuntimeError):
    """An FMU refused a parameter value at set-up (a bad argument, not a failed run)."""


class ModelExchangeInstance:
    """One FMU2Model (Model Exchange), logged through dynstall.fmu's collectors, taken to
    Continuous-Time Mode with `params`, with its Jacobians from fmi2GetDirectionalDerivative."""

    require_directional_derivatives = True

    def __init__(self, package, params: dict, start_inputs: dict | None = None):
        from fmpy.fmi2 import FMU2Model

        from .fmu import collectors, make_callbacks, unique_name

        self.md = package.md
        if self.md.modelExchange is None:
            raise RuntimeError(f"{self.md.modelName}: the FMU has no Model Exchange interface")
        if self.require_directional_derivatives and not self.md.modelExchange.providesDirectionalDerivative:
            raise RuntimeError(f"{self.md.modelName}: providesDirectionalDerivative is false in {package.path}; "
                               "the linearization needs fmi2GetDirectionalDerivative (rebuild with scripts/build-fmu)")
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.name = unique_name(f"flutter-{self.md.modelName}-")
        self.messages: list = []
        collectors[self.name] = self.messages
        self._collectors = collectors
        self.fmu = FMU2Model(guid=self.md.guid, unzipDirectory=str(package.unzip_dir),
                             modelIdentifier=self.md.modelExchange.modelIdentifier, instanceName=self.name)
        self.fmu.instantiate(callbacks=make_callbacks(), loggingOn=True)
        self._alive = True
        self.fmu.setDebugLogging(False, [])
        self.fmu.setDebugLogging(True, ["logStatusWarning", "logStatusDiscard", "logStatusError", "logStatusFatal"])
        self.states = [d.variable.derivative for d in self.md.derivatives]
        self.derivatives = [d.variable for d in self.md.derivatives]
        try:
            self.set_many(params)
            self.fmu.setupExperiment(startTime=0.0)
            self.fmu.enterInitializationMode()
            self.set_many(start_inputs or {})
            self.fmu.exitInitializationMode()
            event_iteration(self.fmu, self.md.modelName)
            self.fmu.enterContinuousTimeMode()
        except Exception as e:
            text = self.error_text()
            self.free()
            raise ParameterRefused(f"{self.md.modelName}: {text or e}") from None

    def error_text(self) -> str:
        return "; ".join(t for s, _, t in self.messages if s >= 2)

    def vr(self, name: str) -> int:
        return self.vars[name].valueReference

    def set_many(self, values: dict):
        for name, value in values.items():
            v = self.vars[name]
            if v.type == "Real":
                self.fmu.setReal([v.valueReference], [float(value)])
            elif v.type in ("Integer", "Enumeration"):
                self.fmu.setInteger([v.valueReference], [int(value)])
            elif v.type == "Boolean":
                self.fmu.setBoolean([v.valueReference], [bool(value)])
            else:
                self.fmu.setString([v.valueReference], [str(value)])

    def set_states(self, x):
        from fmpy.fmi2 import fmi2Real

        n = len(self.states)
        self.fmu.setContinuousStates((fmi2Real * n)(*[float(v) for v in x]), n)

    def jacobian(self, unknowns: list[int], knowns: list[int]):
        """∂unknowns/∂knowns, one fmi2GetDirectionalDerivative per known (a unit seed): exact."""
        import numpy as np

        J = np.empty((len(unknowns), len(knowns)))
        for j, k in enumerate(knowns):
            J[:, j] = self.fmu.getDirectionalDerivative(unknowns, [k], [1.0])
        return J

    def free(self):
        if not self._alive:
            return
        self._alive = False
        for call in (self.fmu.terminate, self.fmu.freeInstance):
            try:
                call()
            except Exception:
                pass
        self._collectors.pop(self.name, None)


# --------------------------------------------------------------------------- the linear system


class Linearization:
    """AirfoilSection + DynamicStall linearized at rest (θ = h = 0, steady V), from the FMUs.

    States x = [the 8 aerodynamic states, h, ḣ, ϕ, ϕ̇]. With the FMUs' Jacobians

        aero:    ẋa = Aa xa + Ba u,   y = [L, M] = Ca xa + Da u,   u = [θ, θ̇, θ̈, h, ḣ, ḧ]
        section: ẋs = As xs + Bs y,   a = [ḧ, ϕ̈] = Sa xs + Sb y   (rows 1 and 3 of As, Bs)

    and the coupling u = Tx xs + Ta a (θ = ϕ, θ̇ = ϕ̇, θ̈ = ϕ̈, h, ḣ, ḧ), the loads satisfy
    y = Ca xa + Dx xs + Dacc a (Dx = Da Tx, Dacc = Da Ta) and a = Sa xs + Sb y, so

        (I − Dacc Sb) y = Ca xa + (Dx + Dacc Sa) xs                      (the added-mass loop)

    exactly (a 2×2 solve: I − Dacc Sb is the structural mass matrix's inverse times the total
    one), and with y = Ya xa + Ys xs:

        A = [[Aa + Ba Ta Sb Ya,   Ba (Tx + Ta (Sa + Sb Ys))],
             [Bs Ya,              As + Bs Ys              ]].
    """

    def __init__(self, model: str = "modified", cg_offset: float = 0.0, section_params: dict | None = None,
                 aero_params: dict | None = None, fmu_dir=FMU_DIR, initial_speed: float = 99.0):
        import numpy as np

        from .fmu import Fmu

        self.model, self.cg_offset = model, float(cg_offset)
        self.section_params = {"cg_offset": self.cg_offset} | dict(section_params or {})
        self._section_pkg = Fmu(pathlib.Path(fmu_dir) / "AirfoilSection.fmu")
        self._aero_pkg = Fmu(pathlib.Path(fmu_dir) / "DynamicStall.fmu")
        section_md_vars = {v.name: v for v in self._section_pkg.md.modelVariables}
        semichord = float((section_params or {}).get("semichord", section_md_vars["semichord"].start))
        self.aero_params = {"model": MODELS[model], "rates": 1, **PAPER_START, "semichord": semichord,
                            "air_density": 1.225, "mach_from_velocity": True} | dict(aero_params or {})
        self.section = self.aero = None
        try:
            self.section = ModelExchangeInstance(self._section_pkg, self.section_params)
            self.aero = ModelExchangeInstance(self._aero_pkg, self.aero_params,
                                              {"velocity": initial_speed, "velocity_rate": 0.0})
        except Exception:
            self.close()
            raise
        s, a = self.section, self.aero
        # Section: A, B do not depend on V.
        s.set_states([0.0] * 4)
        s.set_many({"lift": 0.0, "moment": 0.0})
        unknowns = [v.valueReference for v in s.derivatives]
        known_x = [v.valueReference for v in s.states]
        known_u = [s.vr(n) for n in SECTION_INPUTS]
        J = s.jacobian(unknowns, known_x + known_u)
        self.As, self.Bs = J[:, :4], J[:, 4:]
        names = [v.name for v in s.states]
        self._rows = [names.index("plunge_velocity"), names.index("twist_rate")]  # ḣ' = ḧ, ϕ̇' = ϕ̈
        self.state_names = [v.name for v in a.states] + [f"section.{n}" for n in names]
        self.nominals = np.array([float(v.nominal) if v.nominal is not None else 1.0 for v in a.states + s.states])
        # u = Tx xs + Ta acc, acc = [ḧ, ϕ̈]
        col = {n: i for i, n in enumerate(names)}
        self.Tx = np.zeros((6, 4))
        self.Ta = np.zeros((6, 2))
        self.Tx[AERO_INPUTS.index("pitch"), col["twist"]] = 1.0
        self.Tx[AERO_INPUTS.index("pitch_rate"), col["twist_rate"]] = 1.0
        self.Tx[AERO_INPUTS.index("plunge"), col["plunge"]] = 1.0
        self.Tx[AERO_INPUTS.index("plunge_velocity"), col["plunge_velocity"]] = 1.0
        self.Ta[AERO_INPUTS.index("plunge_acceleration"), 0] = 1.0
        self.Ta[AERO_INPUTS.index("pitch_acceleration"), 1] = 1.0

    def aero_jacobians(self, speed: float):
        """(Aa, Ba, Ca, Da) of DynamicStall at rest at `speed` m/s."""
        a = self.aero
        a.set_states([0.0] * len(a.states))
        a.set_many({n: 0.0 for n in AERO_INPUTS} | {"velocity": float(speed), "velocity_rate": 0.0})
        unknowns = [v.valueReference for v in a.derivatives] + [a.vr(n) for n in AERO_OUTPUTS]
        known_x = [v.valueReference for v in a.states]
        known_u = [a.vr(n) for n in AERO_INPUTS]
        try:
            J = a.jacobian(unknowns, known_x + known_u)
        except Exception as e:
            raise RuntimeError(f"DynamicStall at V = {speed:g} m/s: {a.error_text() or e}") from None
        nx = len(known_x)
        n_der = len(a.derivatives)
        return J[:n_der, :nx], J[:n_der, nx:], J[n_der:, :nx], J[n_der:, nx:]

    def matrix(self, speed: float):
        """The coupled state matrix A (12 × 12) at `speed` m/s."""
        import numpy as np

        Aa, Ba, Ca, Da = self.aero_jacobians(speed)
        Sa, Sb = self.As[self._rows], self.Bs[self._rows]
        Dx, Dacc = Da @ self.Tx, Da @ self.Ta
        G = np.eye(2) - Dacc @ Sb
        Ya = np.linalg.solve(G, Ca)
        Ys = np.linalg.solve(G, Dx + Dacc @ Sa)
        top = np.hstack([Aa + Ba @ self.Ta @ Sb @ Ya, Ba @ (self.Tx + self.Ta @ (Sa + Sb @ Ys))])
        bottom = np.hstack([self.Bs @ Ya, self.As + self.Bs @ Ys])
        return np.vstack([top, bottom])

    def active(self, A):
        """The states that move: a state whose row of A is zero (an unused aerodynamic state:
        Petot's auxiliary, all eight of quasi-steady) stays constant and contributes an exact
        eigenvalue 0 (A is block triangular after a permutation), so it is left out."""
        import numpy as np

        return np.flatnonzero(np.any(A != 0.0, axis=1))

    def eigenvalues(self, speed: float, keep=None):
        import numpy as np

        A = self.matrix(speed)
        keep = self.active(A) if keep is None else keep
        return np.linalg.eigvals(A[np.ix_(keep, keep)])

    def close(self):
        for inst in (self.aero, self.section):
            if inst is not None:
                inst.free()
        self.aero = self.section = None
        for pkg in (self._aero_pkg, self._section_pkg):
            pkg.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


# --------------------------------------------------------------------------- analysis


def track(eigs):
    """Orders the eigenvalues at each speed (rows) so that column j follows one mode: each
    speed is matched to a linear prediction from the two before it by minimal total distance
    (nearest neighbours, one to one). Each eigenvalue is first replaced by its upper
    half-plane representative (λ or its conjugate: a pair has one frequency and one damping
    ratio), so a conjugate pair becomes two equal branches (see `distinct_modes`)."""
    import numpy as np
    from scipy.optimize import linear_sum_assignment

    out = np.array(eigs, dtype=complex)
    out = np.where(out.imag < 0, np.conj(out), out)
    if len(out) == 0:
        return out
    out[0] = out[0][np.lexsort((out[0].real, out[0].imag))]
    for k in range(1, len(out)):
        predicted = out[k - 1] if k == 1 else 2 * out[k - 1] - out[k - 2]
        cost = np.abs(predicted[:, None] - out[k][None, :])
        rows, cols = linear_sum_assignment(cost)
        out[k] = out[k][cols[np.argsort(rows)]]
    return out


def distinct_modes(tracked, rtol: float = 1e-7):
    """Indices of the tracked branches to report: a branch equal everywhere to one already
    kept (the other member of a conjugate pair) is left out."""
    import numpy as np

    keep = []
    for j in range(tracked.shape[1]):
        col = tracked[:, j]
        scale = np.maximum(np.abs(col), 1e-12)
        if not any(np.all(np.abs(tracked[:, i] - col) <= rtol * scale) for i in keep):
            keep.append(j)
    return keep


def damping_and_frequency(lam):
    import numpy as np

    lam = np.asarray(lam)
    mag = np.abs(lam)
    zeta = np.where(mag > 0, -lam.real / np.where(mag > 0, mag, 1.0), 0.0)
    return zeta, np.abs(lam.imag) / (2 * math.pi)


GROUPS = {"lift_circulatory_state": "lift deficiency Γ1", "lift_circulatory_aux": "lift deficiency Γ1",
          "lift_stall_state": "lift stall Γ2", "lift_stall_rate": "lift stall Γ2",
          "moment_stall_state": "moment stall Γm2", "moment_stall_rate": "moment stall Γm2",
          "drag_stall_state": "drag stall Γd2", "drag_stall_rate": "drag stall Γd2"}


def label_modes(lin: "Linearization", speed: float, tracked, reported, keep) -> list[str]:
    """Names for the reported branches, from the uncoupled systems at the first speed (where
    the air adds little): the two branches closest to the section's modes in vacuo are
    "structure 1 (heave)" and "structure 2 (torsion)" (the coupled modes of Eq. 24 without
    loads, lower and higher frequency); every other branch is an aerodynamic mode, named after
    the equation of DynamicStall alone (its Jacobian Aa, block diagonal by equation) whose
    eigenvalue is nearest — several when the eigenvalue is repeated (moment and drag stall
    have equal default coefficients)."""
    import numpy as np
    from scipy.optimize import linear_sum_assignment

    def upper(w):
        return np.where(w.imag < 0, np.conj(w), w)

    first = tracked[0, reported]
    labels = [""] * len(reported)
    vacuo = np.linalg.eigvals(lin.As)
    vacuo = vacuo[vacuo.imag > 0]
    vacuo = vacuo[np.argsort(vacuo.imag)]
    if len(vacuo) == 2 and len(reported) >= 2:
        cost = np.abs(first[:, None] - vacuo[None, :]) / np.abs(vacuo[None, :])
        for r, c in zip(*linear_sum_assignment(cost)):
            labels[r] = ["structure 1 (heave)", "structure 2 (torsion)"][c]
    for r in range(len(reported)):  # the other root of a pair that splits into two real ones
        twin = [q for q in range(len(reported)) if labels[q] and not labels[r]
                and abs(first[q] - first[r]) <= 1e-7 * max(abs(first[q]), 1.0)]
        if twin:
            labels[r] = labels[twin[0]] + ", second real root"
    Aa = lin.aero_jacobians(speed)[0]
    aero = [k for k in keep if not lin.state_names[k].startswith("section.")]
    if aero:
        w, v = np.linalg.eig(Aa[np.ix_(aero, aero)])
        w = upper(w)
        group = [GROUPS.get(lin.state_names[aero[int(np.argmax(np.abs(v[:, i])))]], "aero") for i in range(len(w))]
        for r in range(len(reported)):
            if labels[r]:
                continue
            d = np.abs(w - first[r])
            near = [group[i] for i in np.flatnonzero(d <= d.min() + 1e-6 * max(abs(first[r]), 1.0))]
            labels[r] = "aero: " + " = ".join(dict.fromkeys(near))
    for r in range(len(reported)):
        labels[r] = labels[r] or "mode"
    return labels


@dataclass
class FlutterResult:
    speed: float | None
    frequency_hz: float | None
    bracket: tuple[float, float] | None
    growth_per_s: float | None
    unstable_at_start: bool


def flutter_point(lin: Linearization, speeds, max_real, keep, tolerance=BISECTION_TOLERANCE_MPS) -> FlutterResult:
    """The lowest speed of the grid interval where max Re λ goes from < 0 to ≥ 0, refined by
    bisection on max Re λ(V) until the bracket is ≤ `tolerance` wide; the flutter speed is the
    bracket's midpoint, its frequency |Im λ|/2π of the crossing eigenvalue there."""
    import numpy as np

    if max_real[0] >= 0:
        return FlutterResult(None, None, None, None, True)
    for k in range(len(speeds) - 1):
        if max_real[k] < 0 <= max_real[k + 1]:
            lo, hi = float(speeds[k]), float(speeds[k + 1])
            while hi - lo > tolerance:
                mid = 0.5 * (lo + hi)
                if lin.eigenvalues(mid, keep).real.max() < 0:
                    lo = mid
                else:
                    hi = mid
            v = 0.5 * (lo + hi)
            lam = lin.eigenvalues(v, keep)
            crossing = lam[int(np.argmax(lam.real))]
            return FlutterResult(v, abs(crossing.imag) / (2 * math.pi), (lo, hi), None, False)
    return FlutterResult(None, None, None, None, False)


def analyse(model="modified", cg_offset=0.0, speeds=None, section_params=None, aero_params=None,
            fmu_dir=FMU_DIR, progress: bool = False) -> dict:
    """The whole analysis; returns the JSON document (see the module docstring)."""
    import numpy as np

    speeds = list(speeds or parse_speeds(ArgumentParser(prog=PROG), DEFAULT_SPEEDS))
    with Linearization(model, cg_offset, section_params, aero_params, fmu_dir, initial_speed=speeds[0]) as lin:
        keep = None
        eigs = []
        with Progress(len(speeds), "speeds", "V", enabled=progress) as bar:
            for v in speeds:
                A = lin.matrix(v)
                active = lin.active(A)
                keep = active if keep is None else np.union1d(keep, active)
                eigs.append(A)
                bar.update()
        mats = eigs
        eigs = np.array([np.linalg.eigvals(A[np.ix_(keep, keep)]) for A in mats])
        tracked = track(eigs)
        max_real = tracked.real.max(axis=1)
        fp = flutter_point(lin, speeds, max_real, keep)
        reported = distinct_modes(tracked)
        labels = label_modes(lin, speeds[0], tracked, reported, keep)
        modes = []
        for j, label in zip(reported, labels):
            zeta, f = damping_and_frequency(tracked[:, j])
            modes.append({"label": label, "frequency_hz": [float(x) for x in f],
                          "damping_ratio": [float(x) for x in zeta],
                          "real_part_per_s": [float(x) for x in tracked[:, j].real]})
        flutter_mode = None
        if fp.speed is not None:  # the branch that is unstable at the first grid speed past V_f
            k = min(int(np.searchsorted(speeds, fp.speed)), len(speeds) - 1)
            flutter_mode = int(np.argmax([tracked[k, j].real for j in reported]))
        section_md = {v.name: v for v in lin.section.md.modelVariables}
        section_values = {n: (lin.section_params.get(n, _start(section_md[n])))
                          for n in ("mass", "inertia", "plunge_stiffness", "twist_stiffness", "plunge_damping",
                                    "twist_damping", "semichord", "cg_offset")}
        return {
            "model": model,
            "cg_offset": float(cg_offset),
            "flutter_speed_mps": None if fp.speed is None else round(fp.speed, 4),
            "flutter_frequency_hz": fp.frequency_hz,
            "flutter_bracket_mps": None if fp.bracket is None else list(fp.bracket),
            "flutter_mode": flutter_mode,
            "unstable_at_first_speed": fp.unstable_at_start,
            "speeds_mps": [float(v) for v in speeds],
            "modes": modes,
            "section_parameters": section_values,
            "aero_parameters": {k: v for k, v in lin.aero_params.items()},
            "states": [lin.state_names[i] for i in keep],
            "linearization": "fmi2GetDirectionalDerivative (Model Exchange) of both FMUs at rest, "
                             "added-mass loop solved exactly",
            "bisection_tolerance_mps": BISECTION_TOLERANCE_MPS,
        }


def _start(variable):
    try:
        return float(variable.start)
    except (TypeError, ValueError):
        return variable.start


# --------------------------------------------------------------------------- plot


def plot(result: dict, path: pathlib.Path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    V = np.array(result["speeds_mps"])
    fig, (ax_g, ax_f) = plt.subplots(2, 1, figsize=(8, 8), sharex=True)
    colors = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    for j, mode in enumerate(result["modes"]):
        structural = mode["label"].startswith("structure")
        style = "-" if structural else ":"
        zeta = np.array(mode["damping_ratio"])
        f = np.array(mode["frequency_hz"])
        color = colors[j % len(colors)]
        width = 2.0 if structural else 1.2
        ax_g.plot(V, zeta, style, lw=width, color=color, label=f"{j}: {mode['label']}")
        ax_f.plot(V, f, style, lw=width, color=color)
    ax_g.axhline(0.0, color="k", lw=0.6)
    if result["flutter_speed_mps"] is not None:
        vf, ff = result["flutter_speed_mps"], result["flutter_frequency_hz"]
        ax_g.plot([vf], [0.0], "ko", ms=7, mfc="none")
        ax_f.plot([vf], [ff], "ko", ms=7, mfc="none")
        for ax in (ax_g, ax_f):
            ax.axvline(vf, color="k", lw=0.6, ls="--")
        ax_g.set_title(f"{result['model']}, cg offset {100 * result['cg_offset']:g} %: "
                       f"flutter at {vf:.2f} m/s, {ff:.3f} Hz")
    else:
        ax_g.set_title(f"{result['model']}, cg offset {100 * result['cg_offset']:g} %: no flutter in the range")
    struct = [m for m in result["modes"] if m["label"].startswith("structure")]
    if struct:
        lim = max(0.05, 1.2 * max(abs(z) for m in struct for z in m["damping_ratio"]))
        ax_g.set_ylim(-min(lim, 1.05), min(lim, 1.05))
        fmax = max(max(m["frequency_hz"]) for m in struct)
        ax_f.set_ylim(0, 1.3 * fmax)
    ax_g.set_ylabel("damping ratio ζ = −Re λ / |λ|")
    ax_f.set_ylabel("frequency |Im λ| / 2π (Hz)")
    ax_f.set_xlabel("V (m/s)")
    ax_g.legend(fontsize=7, loc="best")
    for ax in (ax_g, ax_f):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=110, metadata={"Software": None})
    plt.close(fig)


# --------------------------------------------------------------------------- command line


def build_parser() -> ArgumentParser:
    p = ArgumentParser(prog=PROG, description=__doc__)
    p.add_argument("--model", default="modified", choices=list(MODELS), help="DynamicStall's aerodynamic model")
    p.add_argument("--cg-offset", type=float, default=0.0,
                   help="centre of mass aft of the elastic axis (the quarter chord), fraction of the chord 2b")
    p.add_argument("--speeds", default=DEFAULT_SPEEDS, metavar="START:STOP:STEP",
                   help="the speed grid, m/s; the flutter speed is then bisected to 0.01 m/s")
    p.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a parameter of AirfoilSection or DynamicStall (section.NAME, aero.NAME, or a bare name: "
                        "the FMU that has it; semichord and max_step: both); repeatable")
    p.add_argument("--out", default="out/flutter", help="output folder (flutter.json, flutter.png)")
    p.add_argument("--fmu-dir", default=str(FMU_DIR), help="where DynamicStall.fmu and AirfoilSection.fmu are")
    p.add_argument("--plot", action=__import__("argparse").BooleanOptionalAction, default=True,
                   help="write flutter.png")
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    parser.check_finite("--cg-offset", args.cg_offset)
    speeds = parse_speeds(parser, args.speeds)
    section_params, aero_params = split_sets(parser, args.set)
    check_physics(parser, args.cg_offset, speeds, section_params, aero_params)
    parser.check_output("--out", args.out, folder=True)
    parser.arguments_checked()
    fmu_dir = pathlib.Path(args.fmu_dir)
    for name in ("DynamicStall.fmu", "AirfoilSection.fmu"):
        if not (fmu_dir / name).is_file():
            parser.bad("--fmu-dir", f"{fmu_dir}: no {name} (build it with scripts/build-fmu)")
    try:
        result = analyse(args.model, args.cg_offset, speeds, section_params, aero_params, fmu_dir, progress=True)
    except ParameterRefused as e:  # a value the FMU refuses at set-up is a bad argument
        text = str(e)
        parser.bad("--cg-offset" if "cg_offset" in text or not args.set else "--set", f"refused by the FMU: {text}")
    except Exception as e:  # an FMU call that failed: the run failed
        return fail(PROG, str(e) or type(e).__name__)
    out = pathlib.Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "flutter.json").write_text(json.dumps(result, indent=1) + "\n")
    if args.plot:
        plot(result, out / "flutter.png")
    vf = result["flutter_speed_mps"]
    if vf is None:
        print(f"{args.model}, cg offset {args.cg_offset:g}: no flutter between {speeds[0]:g} and {speeds[-1]:g} m/s"
              + (" (unstable already at the first speed)" if result["unstable_at_first_speed"] else ""))
    else:
        print(f"{args.model}, cg offset {args.cg_offset:g}: flutter at {vf:.2f} m/s, "
              f"{result['flutter_frequency_hz']:.4f} Hz")
    print(out / "flutter.json")
    if args.plot:
        print(out / "flutter.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
