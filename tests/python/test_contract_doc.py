"""docs/contract.md agrees with the model descriptions.

Truth: modelDescription/<ID>/modelDescription.xml, the single source of the variable tables
(docs/contract.md, Variables), read here with xml.etree and nothing else. Every FMU that has a
model description must have a subsection "### <ID>" under "## Variables" in which every
variable of the XML appears with the same value reference, causality, variability, type, unit
and start value (and, for an enumeration, every item as "name = value"), and no variable
appears that the XML lacks. The output-dependency tables must equal the ModelStructure, the
capability table of "## Behaviour" the CoSimulation attributes, and the log-category table of
"## Errors and logging" the LogCategories. The last tests plant errors in a copy of the page
and check that the comparison reports each one, so a check that cannot fail is caught too.

Deliberately self-contained (no project imports): it reads two kinds of files and compares.
"""

from __future__ import annotations

import pathlib
import re
import xml.etree.ElementTree as ET

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
CONTRACT = REPO / "docs" / "contract.md"
MODEL_DESCRIPTIONS = sorted((REPO / "modelDescription").glob("*/modelDescription.xml"))
FMU_IDS = [p.parent.name for p in MODEL_DESCRIPTIONS]

SECTIONS = ["Variables", "Conventions", "Behaviour", "FMU state", "Errors and logging", "Reproducibility"]
VARIABLE_COLUMNS = ["name", "value reference", "causality", "variability", "type", "unit", "start", "meaning"]
DEPENDENCY_COLUMNS = ["output", "depends directly on"]
NONE = "—"
CAPABILITIES = [
    "canHandleVariableCommunicationStepSize",
    "canInterpolateInputs",
    "maxOutputDerivativeOrder",
    "canRunAsynchronuously",
    "canBeInstantiatedOnlyOncePerProcess",
    "canNotUseMemoryManagementFunctions",
    "canGetAndSetFMUstate",
    "canSerializeFMUstate",
    "providesDirectionalDerivative",
]


# ------------------------------------------------------------------ reading the page


def sections(text: str, level: int) -> dict[str, str]:
    """{heading: body} of the headings of exactly `level` #s (a body ends at the next heading
    of that level or a higher one)."""
    out: dict[str, str] = {}
    current = None
    lines: list[str] = []
    for line in text.splitlines():
        m = re.match(r"^(#+) (.*)$", line)
        if m and len(m.group(1)) <= level:
            if current is not None:
                out[current] = "\n".join(lines)
            current = m.group(2).strip() if len(m.group(1)) == level else None
            lines = []
        elif current is not None:
            lines.append(line)
    if current is not None:
        out[current] = "\n".join(lines)
    return out


def cells(line: str) -> list[str]:
    """The cells of one Markdown table row; `\\|` is a literal bar inside a cell."""
    inner = line.strip()[1:-1]
    return [c.strip().replace("\\|", "|") for c in re.split(r"(?<!\\)\|", inner)]


def tables(text: str) -> list[tuple[list[str], list[list[str]]]]:
    """Every Markdown table in `text`: (header cells, data rows)."""
    found = []
    block: list[str] = []
    for line in text.splitlines() + [""]:
        stripped = line.strip()
        if stripped.startswith("|") and stripped.endswith("|") and len(stripped) > 1:
            block.append(stripped)
            continue
        if len(block) >= 2 and re.fullmatch(r"[|\s:-]+", block[1]):
            found.append(([c.lower() for c in cells(block[0])], [cells(r) for r in block[2:]]))
        block = []
    return found


def plain(cell: str) -> str:
    return cell.strip().strip("`").strip()


def doc_variables(section: str) -> tuple[dict[str, dict[str, str]], list[str]]:
    """{name: {column: cell}} from every variable table of one FMU's subsection, and the
    problems met while reading (duplicate rows, short rows)."""
    rows: dict[str, dict[str, str]] = {}
    problems = []
    for header, body in tables(section):
        if header != VARIABLE_COLUMNS:
            continue
        for row in body:
            if len(row) != len(header):
                problems.append(f"table row {row!r}: {len(row)} cells, the header has {len(header)}")
                continue
            entry = dict(zip(header, row))
            name = plain(entry["name"])
            if name in rows:
                problems.append(f"{name}: listed twice")
            rows[name] = entry
    return rows, problems


def doc_dependencies(section: str) -> dict[str, list[str]]:
    deps: dict[str, list[str]] = {}
    for header, body in tables(section):
        if header != DEPENDENCY_COLUMNS:
            continue
        for output, on in body:
            names = [] if plain(on) == NONE else [plain(n) for n in on.split(",")]
            deps[plain(output)] = names
    return deps


# ------------------------------------------------------------------ reading the XML


def xml_root(fmu_id: str) -> ET.Element:
    return ET.parse(REPO / "modelDescription" / fmu_id / "modelDescription.xml").getroot()


def xml_variables(root: ET.Element) -> list[dict]:
    enumerations = {
        t.get("name"): [(i.get("name"), i.get("value")) for i in t.find("Enumeration").findall("Item")]
        for t in root.iter("SimpleType")
        if t.find("Enumeration") is not None
    }
    out = []
    for sv in root.find("ModelVariables").findall("ScalarVariable"):
        typed = next(iter(sv))
        out.append({
            "name": sv.get("name"),
            "value reference": sv.get("valueReference"),
            "causality": sv.get("causality", "local"),
            "variability": sv.get("variability", "continuous"),
            "type": typed.tag,
            "unit": typed.get("unit"),
            "start": typed.get("start"),
            "items": enumerations.get(typed.get("declaredType"), []),
        })
    return out


def xml_dependencies(root: ET.Element) -> dict[str, list[str]]:
    names = [sv.get("name") for sv in root.find("ModelVariables").findall("ScalarVariable")]
    deps = {}
    for u in root.find("ModelStructure").find("Outputs").findall("Unknown"):
        listed = (u.get("dependencies") or "").split()
        deps[names[int(u.get("index")) - 1]] = [names[int(i) - 1] for i in listed]
    return deps


# ------------------------------------------------------------------ comparing


def same_start(doc: str, var: dict) -> bool:
    xml = var["start"]
    doc = plain(doc)
    if xml is None:
        return doc == NONE
    if var["type"] == "String":
        return doc.strip('"') == xml and doc.startswith('"') and doc.endswith('"')
    if var["type"] == "Boolean":
        return doc.lower() == xml.lower()
    try:
        if var["type"] == "Real":
            return float(doc) == float(xml)
        return int(doc) == int(xml)
    except ValueError:
        return False


def compare_variables(text: str, fmu_id: str, root: ET.Element) -> list[str]:
    """Every way the page's table for `fmu_id` differs from its model description."""
    variables = sections(text, 2).get("Variables")
    if variables is None:
        return ["no section '## Variables'"]
    section = sections(variables, 3).get(fmu_id)
    if section is None:
        return [f"no subsection '### {fmu_id}' under '## Variables'"]
    rows, problems = doc_variables(section)
    xml_vars = xml_variables(root)
    for var in xml_vars:
        name = var["name"]
        row = rows.get(name)
        if row is None:
            problems.append(f"{name}: in the model description, missing from the page")
            continue
        for column in ("value reference", "causality", "variability", "type"):
            if plain(row[column]) != var[column]:
                problems.append(f"{name}: {column} is {plain(row[column])!r} on the page, {var[column]!r} in the XML")
        unit = plain(row["unit"])
        if unit != (var["unit"] if var["unit"] is not None else NONE):
            problems.append(f"{name}: unit is {unit!r} on the page, {var['unit']!r} in the XML")
        if not same_start(row["start"], var):
            problems.append(f"{name}: start is {plain(row['start'])!r} on the page, {var['start']!r} in the XML")
        for item, value in var["items"]:
            if not re.search(rf"(?<![\w]){re.escape(item)}\s*=\s*{value}(?!\d)", row["meaning"]):
                problems.append(f"{name}: enumeration item '{item} = {value}' not in its meaning")
        if not row["meaning"].strip() or plain(row["meaning"]) == NONE:
            problems.append(f"{name}: no meaning given")
    known = {v["name"] for v in xml_vars}
    for name in rows:
        if name not in known:
            problems.append(f"{name}: on the page, not in the model description")
    xml_deps = xml_dependencies(root)
    doc_deps = doc_dependencies(section)
    for output, on in xml_deps.items():
        if output not in doc_deps:
            problems.append(f"{output}: dependencies missing from the page")
        elif sorted(doc_deps[output]) != sorted(on):
            problems.append(f"{output}: depends on {doc_deps[output]} on the page, {on} in the XML")
    for output in doc_deps:
        if output not in xml_deps:
            problems.append(f"{output}: dependencies on the page, but not an output in the XML")
    return problems


def contract_text() -> str:
    return CONTRACT.read_text(encoding="utf-8")


# ------------------------------------------------------------------ tests


def test_there_are_model_descriptions():
    assert set(FMU_IDS) >= {"DynamicStall", "AirfoilSection"}, FMU_IDS


def test_contract_has_the_sections_others_cite():
    headings = list(sections(contract_text(), 2))
    missing = [s for s in SECTIONS if s not in headings]
    assert not missing, f"docs/contract.md lacks the sections {missing}; it has {headings}"


@pytest.mark.parametrize("fmu_id", FMU_IDS)
def test_variable_table_matches_model_description(fmu_id):
    problems = compare_variables(contract_text(), fmu_id, xml_root(fmu_id))
    assert not problems, f"docs/contract.md, Variables, {fmu_id}:\n" + "\n".join(problems)


@pytest.mark.parametrize("fmu_id", FMU_IDS)
def test_contract_names_the_model_description_as_source(fmu_id):
    assert f"modelDescription/{fmu_id}/modelDescription.xml" in sections(contract_text(), 2)["Variables"]


@pytest.mark.parametrize("fmu_id", FMU_IDS)
def test_capability_table_matches_model_description(fmu_id):
    cs = xml_root(fmu_id).find("CoSimulation")
    table = {}
    for header, body in tables(sections(contract_text(), 2)["Behaviour"]):
        if header == ["capability", "value"]:
            table = {plain(k): plain(v) for k, v in body}
    assert table, "no '| capability | value |' table in Behaviour"
    for name in CAPABILITIES:
        assert table.get(name) == cs.get(name), f"{name}: {table.get(name)!r} on the page, {cs.get(name)!r} in the XML"


@pytest.mark.parametrize("fmu_id", FMU_IDS)
def test_log_category_table_matches_model_description(fmu_id):
    declared = [c.get("name") for c in xml_root(fmu_id).find("LogCategories").findall("Category")]
    listed = []
    for header, body in tables(sections(contract_text(), 2)["Errors and logging"]):
        if header and header[0] == "category":
            listed = [plain(row[0]) for row in body]
    assert sorted(listed) == sorted(declared)


# The check itself must be able to fail: plant one error at a time in the page's text and
# require a problem that names the variable concerned.

PLANTED = [
    ("a wrong value reference", "| `velocity` | 7 |", "| `velocity` | 70 |", "DynamicStall", "velocity"),
    ("a wrong causality", "| `CL` | 10 | output |", "| `CL` | 10 | local |", "DynamicStall", "CL"),
    ("a wrong unit", "| `semichord` | 100 | parameter | fixed | Real | m |",
     "| `semichord` | 100 | parameter | fixed | Real | mm |", "DynamicStall", "semichord"),
    ("a wrong start", "| Real | kg | 7.95 |", "| Real | kg | 7.9 |", "AirfoilSection", "mass"),
    ("a wrong enumeration item", "petot = 2", "petot = 4", "DynamicStall", "model"),
    ("a wrong dependency", "| `mach` | `velocity` |", "| `mach` | `pitch` |", "DynamicStall", "mach"),
]


@pytest.mark.parametrize("what, old, new, fmu_id, name", PLANTED, ids=[p[0] for p in PLANTED])
def test_comparison_reports_a_planted_error(what, old, new, fmu_id, name):
    text = contract_text()
    assert text.count(old) == 1, f"the planted text {old!r} must occur once in the page"
    problems = compare_variables(text.replace(old, new), fmu_id, xml_root(fmu_id))
    assert any(p.startswith(name + ":") for p in problems), f"{what} not reported: {problems}"


def test_comparison_reports_a_missing_and_an_extra_variable():
    text = contract_text()
    row = next(line for line in text.splitlines() if line.startswith("| `cg_offset` |"))
    problems = compare_variables(text.replace(row + "\n", ""), "AirfoilSection", xml_root("AirfoilSection"))
    assert any(p.startswith("cg_offset: in the model description, missing") for p in problems), problems
    extra = row.replace("`cg_offset` | 107", "`cg_offset_deg` | 108")
    problems = compare_variables(text.replace(row, row + "\n" + extra), "AirfoilSection", xml_root("AirfoilSection"))
    assert any(p.startswith("cg_offset_deg: on the page, not in the model description") for p in problems), problems
