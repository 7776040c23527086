"""The SSP 1.0 package of the paper's aeroelastic case (Laxman & Venkatesan 2007, Section III.B):
`target/ssp/Aeroelastic.ssp`, the coupled system for co-simulation masters other than this
repository's own (libcosim, fmpy.ssp, OMSimulator, …).

The package holds SystemStructure.ssd and, in resources/, the three FMUs of this crate:

- ``signals`` (PrescribedMotion.fmu): θ(t) = θ0 − θ1 cos Ωt added to the twist it receives,
  V(t) = V0 (1 + μ cos Ωt), and their exact rates — the source and the sum an SSP connection
  cannot express;
- ``aero`` (DynamicStall.fmu): the aerodynamics, fed pitch θ + ϕ (and rates) by ``signals``,
  plunge h (and rates) by ``section``;
- ``section`` (AirfoilSection.fmu): Eq. 24, fed lift and moment by ``aero``.

Parameter bindings (inline ssv:ParameterSet per component) carry the paper's Section III.B
values — the section, the semichord of both, the forcing, the cg offset. Enumeration
parameters are not bound: libcosim ignores FMI 2.0 Enumeration variables and aborts on an
ssv:Enumeration (docs/ssp.md), so DynamicStall runs with its start values model = modified,
airfoil = naca0012, rates = differentiate. DefaultExperiment: 0 to 40 s, with the OSP
annotation of libcosim's fixed-step algorithm at the paper's step 0.00314 s.

Validation: the SSD against SystemStructureDescription.xsd and every inline parameter set
against SystemStructureParameterValues.xsd, the SSP 1.0 schemas fmpy ships (fmpy/ssp/schema/),
with lxml; `build` refuses to write an invalid package.
"""

from __future__ import annotations

import io
import os
import pathlib
import zipfile
from dataclasses import dataclass

from ..paths import FMU_DIR, REPO

#: where scripts/build-ssp writes the package
SSP_DIR = REPO / "target" / "ssp"
DEFAULT_SSP = SSP_DIR / "Aeroelastic.ssp"

NS = {
    "ssd": "http://ssp-standard.org/SSP1/SystemStructureDescription",
    "ssc": "http://ssp-standard.org/SSP1/SystemStructureCommon",
    "ssv": "http://ssp-standard.org/SSP1/SystemStructureParameterValues",
    "osp": "http://opensimulationplatform.com/SSP/OSPAnnotations",
}

#: component name -> FMU file in the package (and in target/fmu/)
COMPONENTS = {"signals": "PrescribedMotion.fmu", "aero": "DynamicStall.fmu", "section": "AirfoilSection.fmu"}

#: (start component, start connector, end component, end connector): the system of
#: dynstall.cosim.aeroelastic.connections() with the sum and the sources in ``signals``
CONNECTIONS = [
    ("signals", "pitch", "aero", "pitch"),
    ("signals", "pitch_rate", "aero", "pitch_rate"),
    ("signals", "pitch_acceleration", "aero", "pitch_acceleration"),
    ("signals", "velocity", "aero", "velocity"),
    ("signals", "velocity_rate", "aero", "velocity_rate"),
    ("section", "plunge", "aero", "plunge"),
    ("section", "plunge_velocity", "aero", "plunge_velocity"),
    ("section", "plunge_acceleration", "aero", "plunge_acceleration"),
    ("section", "twist", "signals", "twist"),
    ("section", "twist_rate", "signals", "twist_rate"),
    ("section", "twist_acceleration", "signals", "twist_acceleration"),
    ("aero", "lift", "section", "lift"),
    ("aero", "moment", "section", "moment"),
]

#: the paper's Section III.B step, s (communication step and the FMUs' max_step)
STEP_S = 0.00314
#: the DefaultExperiment's stop time, s
STOP_TIME_S = 40.0


def parameters(cg_offset: float = 0.0) -> dict:
    """The Real parameter bindings per component: the paper's Section III.B (forcing from
    dynstall.cosim.aeroelastic, section from dynstall.cosim.section; the stiffnesses are the
    paper's K_h = 4396 N/m, K_ϕ = 734.2 N·m/rad), the centre of mass `cg_offset` (fraction of the
    chord aft of the elastic axis)."""
    from ..cosim import aeroelastic as ae
    from ..cosim import section as sec

    return {
        "signals": {
            "pitch_mean": ae.PITCH_MEAN_RAD,
            "pitch_amplitude": ae.PITCH_AMPLITUDE_RAD,
            "frequency": ae.OMEGA_RADPS,
            "velocity_mean": ae.VELOCITY_MEAN_MPS,
            "velocity_amplitude": ae.VELOCITY_RELATIVE_AMPLITUDE,
        },
        "aero": {"semichord": sec.SEMICHORD_M, "max_step": STEP_S},
        "section": {
            "mass": sec.MASS_KG,
            "inertia": sec.INERTIA_KGM2,
            "plunge_stiffness": 4396.0,
            "twist_stiffness": 734.2,
            "semichord": sec.SEMICHORD_M,
            "cg_offset": float(cg_offset),
            "max_step": STEP_S,
        },
    }


@dataclass
class _Fmu:
    path: pathlib.Path
    md: object


def _read(fmu_dir: pathlib.Path) -> dict:
    from fmpy import read_model_description

    out = {}
    for name, file in COMPONENTS.items():
        path = fmu_dir / file
        if not path.is_file():
            raise FileNotFoundError(f"{path} not found (scripts/build-fmu writes it)")
        out[name] = _Fmu(path, read_model_description(str(path), validate=False))
    return out


def ssd_xml(fmus: dict, cg_offset: float = 0.0) -> bytes:
    """SystemStructure.ssd for the FMUs read by `_read` (connectors: every input and output of
    each FMU, with its unit; units: those used, with their base units from the FMUs)."""
    from lxml import etree

    ssd, ssc, ssv, osp = (f"{{{NS[k]}}}" for k in ("ssd", "ssc", "ssv", "osp"))
    root = etree.Element(ssd + "SystemStructureDescription", nsmap=NS, version="1.0", name="Aeroelastic",
                         description="Laxman and Venkatesan (J. Aircraft 44(4), 2007, DOI 10.2514/1.24587), "
                                     "Section III.B: a typical section (AirfoilSection) with dynamic-stall "
                                     "aerodynamics (DynamicStall), prescribed pitch and pulsating flow "
                                     "(PrescribedMotion)",
                         generationTool="dynstall.ssp (DynamicStall FMU repository)")
    system = etree.SubElement(root, ssd + "System", name="Aeroelastic",
                              description=f"the paper's aeroelastic case, cg offset {cg_offset:g} of the chord")
    elements = etree.SubElement(system, ssd + "Elements")
    values = parameters(cg_offset)
    units: dict = {}
    for name, fmu in fmus.items():
        comp = etree.SubElement(elements, ssd + "Component", name=name, type="application/x-fmu-sharedlibrary",
                                source=f"resources/{COMPONENTS[name]}")
        connectors = etree.SubElement(comp, ssd + "Connectors")
        for v in fmu.md.modelVariables:
            if v.causality not in ("input", "output") or v.type != "Real":
                continue
            c = etree.SubElement(connectors, ssd + "Connector", name=v.name, kind=v.causality)
            attrs = {"unit": v.unit} if v.unit else {}
            etree.SubElement(c, ssc + "Real", **attrs)
            if v.unit:
                units[v.unit] = next(u for u in fmu.md.unitDefinitions if u.name == v.unit)
        bindings = etree.SubElement(comp, ssd + "ParameterBindings")
        binding = etree.SubElement(bindings, ssd + "ParameterBinding")
        pv = etree.SubElement(binding, ssd + "ParameterValues")
        pset = etree.SubElement(pv, ssv + "ParameterSet", version="1.0", name=f"{name}_section_III_B")
        params = etree.SubElement(pset, ssv + "Parameters")
        known = {v.name: v for v in fmu.md.modelVariables}
        for pname, value in values[name].items():
            if known.get(pname) is None or known[pname].causality != "parameter":
                raise ValueError(f"{COMPONENTS[name]} has no parameter {pname}")
            p = etree.SubElement(params, ssv + "Parameter", name=pname)
            attrs = {"value": repr(float(value))}
            if known[pname].unit:
                attrs["unit"] = known[pname].unit
            etree.SubElement(p, ssv + "Real", **attrs)
    conns = etree.SubElement(system, ssd + "Connections")
    for a, ac, b, bc in CONNECTIONS:
        etree.SubElement(conns, ssd + "Connection", startElement=a, startConnector=ac, endElement=b, endConnector=bc)
    unit_el = etree.SubElement(root, ssd + "Units")
    for uname in sorted(units):
        u = etree.SubElement(unit_el, ssc + "Unit", name=uname)
        base = units[uname].baseUnit
        attrs = {}
        if base is not None:
            for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad"):
                x = getattr(base, k, 0)
                if x:
                    attrs[k] = str(int(x))
            if getattr(base, "factor", 1.0) not in (None, 1.0):
                attrs["factor"] = repr(float(base.factor))
            if getattr(base, "offset", 0.0) not in (None, 0.0):
                attrs["offset"] = repr(float(base.offset))
        etree.SubElement(u, ssc + "BaseUnit", **attrs)
    experiment = etree.SubElement(root, ssd + "DefaultExperiment", startTime="0", stopTime=repr(STOP_TIME_S))
    ann = etree.SubElement(etree.SubElement(experiment, ssd + "Annotations"), ssc + "Annotation",
                           type="com.opensimulationplatform")
    algorithm = etree.SubElement(ann, osp + "Algorithm")
    etree.SubElement(algorithm, osp + "FixedStepAlgorithm", baseStepSize=repr(STEP_S))
    return etree.tostring(root, xml_declaration=True, encoding="UTF-8", pretty_print=True)


def schema_dir() -> pathlib.Path:
    """The SSP 1.0 schemas fmpy ships."""
    import fmpy

    return pathlib.Path(os.path.dirname(fmpy.__file__)) / "ssp" / "schema"


def validate_ssd(xml: bytes) -> list[str]:
    """Errors of the SSD against SystemStructureDescription.xsd and of each inline parameter set
    against SystemStructureParameterValues.xsd (empty: valid)."""
    from lxml import etree

    errors = []
    root = etree.parse(io.BytesIO(xml)).getroot()
    ssd_schema = etree.XMLSchema(file=str(schema_dir() / "SystemStructureDescription.xsd"))
    if not ssd_schema.validate(root):
        errors += [f"SystemStructure.ssd line {e.line}: {e.message}" for e in ssd_schema.error_log]
    ssv_schema = etree.XMLSchema(file=str(schema_dir() / "SystemStructureParameterValues.xsd"))
    for pset in root.iterfind(".//ssd:ParameterValues/ssv:ParameterSet", namespaces=NS):
        standalone = etree.fromstring(etree.tostring(pset))
        if not ssv_schema.validate(standalone):
            errors += [f"parameter set {pset.get('name')} line {e.line}: {e.message}" for e in ssv_schema.error_log]
    return errors


def _zip_entry(zf: zipfile.ZipFile, name: str, data: bytes):
    info = zipfile.ZipInfo(name, date_time=(1980, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = 0o644 << 16
    zf.writestr(info, data)


def build(out: os.PathLike | str = DEFAULT_SSP, fmu_dir: os.PathLike | str = FMU_DIR, cg_offset: float = 0.0) -> pathlib.Path:
    """Writes the package (deterministic: fixed dates, fixed order) after validating its SSD;
    raises ValueError with the schema errors if it is not valid."""
    fmus = _read(pathlib.Path(fmu_dir))
    xml = ssd_xml(fmus, cg_offset)
    errors = validate_ssd(xml)
    if errors:
        raise ValueError("SystemStructure.ssd is not valid SSP 1.0:\n" + "\n".join(errors))
    out = pathlib.Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_suffix(".ssp.tmp")
    with zipfile.ZipFile(tmp, "w") as zf:
        _zip_entry(zf, "SystemStructure.ssd", xml)
        for name in COMPONENTS:
            _zip_entry(zf, f"resources/{COMPONENTS[name]}", fmus[name].path.read_bytes())
    tmp.replace(out)
    return out


def validate_package(path: os.PathLike | str) -> list[str]:
    """Schema errors of the SSD inside a package, and resources its components name but it lacks."""
    with zipfile.ZipFile(path) as zf:
        xml = zf.read("SystemStructure.ssd")
        names = set(zf.namelist())
    errors = validate_ssd(xml)
    from lxml import etree

    root = etree.fromstring(xml)
    for comp in root.iterfind(".//ssd:Component", namespaces=NS):
        if comp.get("source") not in names:
            errors.append(f"component {comp.get('name')}: {comp.get('source')} is not in the package")
    return errors


def main(argv=None) -> int:
    """dynstall-build-ssp: writes the package, prints its path."""
    from ..cli import ArgumentParser, fail, prog_name
    from ..cosim import section

    p = ArgumentParser(prog=prog_name("dynstall-build-ssp"), description=__doc__)
    p.add_argument("--out", default=str(DEFAULT_SSP), help="the package to write")
    p.add_argument("--fmu-dir", default=str(FMU_DIR), help="where the three FMUs are (scripts/build-fmu)")
    p.add_argument("--cg-offset", type=float, default=0.0,
                   help="centre of mass aft of the elastic axis, fraction of the chord 2b")
    args = p.parse_args(argv)
    p.check_finite("--cg-offset", args.cg_offset)
    if not section.cg_offset_is_definite(args.cg_offset):
        p.bad("--cg-offset", f"{args.cg_offset:g}: |cg_offset| must be < {section.cg_offset_limit():.6f} "
                             "(the section's mass matrix must be positive definite)")
    p.check_output("--out", args.out)
    p.arguments_checked()
    for name in ("DynamicStall.fmu", "AirfoilSection.fmu", "PrescribedMotion.fmu"):
        if not (pathlib.Path(args.fmu_dir) / name).is_file():
            p.bad("--fmu-dir", f"{args.fmu_dir}: no {name} there (build it with scripts/build-fmu)")
    try:
        path = build(args.out, args.fmu_dir, args.cg_offset)
    except (OSError, ValueError) as e:
        return fail(p.prog, str(e))
    print(path)
    return 0
