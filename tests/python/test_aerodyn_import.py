"""scripts/aerodyn2csv: an OpenFAST/AeroDyn airfoil file (read with openfast-io) becomes the polar CSV
of airfoil=table, holding exactly the file's numbers, and the FMU loads that CSV.

Truths: the numbers written in tests/data/synthetic_cambered.dat (transcribed here independently of
openfast-io by splitting the lines after NumAlf), the line the file was made from (cl = 0.11 (alpha + 2)
over -14..12 deg), and the static limit of the ONERA model, CL = table + (C(0) - 1) CzL (docs/models.md:
C(0) = A3/B3 of Eq. 15; Cm, Cd equal the table).
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from dynstall import aerodyn2csv

from conftest import FMI2_ERROR, REPO, entry_point, messages_text

AIRFOIL_FILE = REPO / "tests" / "data" / "synthetic_cambered.dat"



def table_as_written(path=AIRFOIL_FILE):
    """The rows of the (single) table: the NumAlf lines that follow the NumAlf line, `!` lines skipped."""
    lines = path.read_text().splitlines()
    at = next(i for i, l in enumerate(lines) if "NumAlf" in l.split("!")[0])
    n = int(lines[at].split()[0])
    rows = [l.split() for l in lines[at + 1:] if l.strip() and not l.strip().startswith("!")]
    assert len(rows) == n
    return np.array([[float(x) for x in r[:4]] for r in rows])


def read_csv(path):
    with open(path) as f:
        body = [l for l in f if not l.startswith("#")]
    assert body[0].strip() == "alpha_deg,cl,cd,cm"
    return np.array([[float(x) for x in l.split(",")] for l in body[1:]])


def test_converted_csv_holds_exactly_the_files_table(tmp_path):
    out = tmp_path / "polar.csv"
    t = aerodyn2csv.convert(str(AIRFOIL_FILE), str(out))
    assert (t.n_tables, t.reynolds, len(t.alpha_deg)) == (1, 0.75e6, 60)
    written, truth = read_csv(out), table_as_written()
    assert written.shape == truth.shape == (60, 4)
    assert np.array_equal(written, truth), np.argwhere(written != truth)
    text = out.read_text()
    assert "openfast-io 5.0.0" in text and "synthetic_cambered.dat" in text


def test_alpha_range_and_missing_moment_column(tmp_path):
    out = tmp_path / "polar.csv"
    t = aerodyn2csv.convert(str(AIRFOIL_FILE), str(out), columns=(1, 2, 3, 0), alpha_range=(-30, 30))
    written, truth = read_csv(out), table_as_written()
    keep = (truth[:, 0] >= -30) & (truth[:, 0] <= 30)
    assert np.array_equal(written[:, :3], truth[keep, :3])
    assert np.all(written[:, 3] == 0.0)
    assert any("no Cm column" in n for n in t.notes)


def test_command_line(tmp_path):
    out = tmp_path / "cli.csv"
    p = subprocess.run([entry_point("dynstall-aerodyn2csv"), str(AIRFOIL_FILE), "-o", str(out)],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 0, p.stderr
    assert p.stdout.strip() == str(out)
    assert "60 rows" in p.stderr
    assert np.array_equal(read_csv(out), table_as_written())


def _variant(tmp_path, name, edit):
    lines = AIRFOIL_FILE.read_text().splitlines(keepends=True)
    path = tmp_path / name
    path.write_text("".join(edit(lines)))
    return path


def _replace_row(alpha: str, new: str):
    def edit(lines):
        return [new + "\n" if l.split()[:1] == [alpha] else l for l in lines]
    return edit


# (file variant, words the message must contain). Line 86 is the row of alpha = 4 deg.
BAD_FILES = {
    "truncated": (lambda ls: ls[:80], ["truncated.dat", "ends before the airfoil table"]),
    "not_a_number": (_replace_row("4.00", "  4.00  0.66x0  0.0097  -0.0376"), ["line 86", "0.66x0"]),
    "short_row": (_replace_row("4.00", "  4.00  0.66"), ["line 86", "IndexError"]),
    "not_increasing": (_replace_row("4.00", "  2.00  0.66  0.0097  -0.0376"), ["row 32", "does not increase"]),
    "not_finite": (_replace_row("4.00", "  4.00  nan  0.0097  -0.0376"), ["row 32", "not all finite"]),
    "bad_row_count": (lambda ls: [l.replace("60    ", "six   ", 1) if "NumAlf" in l else l for l in ls],
                      ["NumAlf", "line 52"]),
    "empty": (lambda ls: [], ["ends before"]),
}


@pytest.mark.parametrize("case", sorted(BAD_FILES))
def test_unreadable_files_give_a_clear_error(tmp_path, case):
    edit, words = BAD_FILES[case]
    path = _variant(tmp_path, f"{case}.dat", edit)
    p = subprocess.run([entry_point("dynstall-aerodyn2csv"), str(path), "-o", str(tmp_path / "x.csv")],
                       capture_output=True, text=True, timeout=60)
    assert p.returncode == 1, (p.stdout, p.stderr)
    assert str(path) in p.stderr, p.stderr
    for w in words:
        assert w in p.stderr, p.stderr
    assert "Traceback" not in p.stderr
    assert not (tmp_path / "x.csv").exists()


def test_missing_file_and_table(tmp_path):
    with pytest.raises(aerodyn2csv.ConversionError, match="no such file"):
        aerodyn2csv.convert(str(tmp_path / "none.dat"), str(tmp_path / "x.csv"))
    with pytest.raises(aerodyn2csv.ConversionError, match="table 2 asked for, the file has 1"):
        aerodyn2csv.convert(str(AIRFOIL_FILE), str(tmp_path / "x.csv"), table=2)


def test_converted_polar_loads_in_the_fmu_and_gives_its_static_loads(tmp_path, new_instance):
    out = tmp_path / "synthetic.csv"
    aerodyn2csv.convert(str(AIRFOIL_FILE), str(out))
    truth = table_as_written()
    c0 = 0.0439425 / 0.0439075  # C(0) = A3/B3 of Eq. 15 (the FMU's default ck_A3, ck_B3)
    for alpha_deg in (4.0, 16.0, 25.0):  # attached; stalled; deep stall
        inst = new_instance(initialize=False)
        inst.fmu.setDebugLogging(True, ["logEvents"])
        inst.initialize({"airfoil": "table", "polar_file": str(out), "rates": "inputs"},
                        {"pitch": math.radians(alpha_deg), "velocity": 99.0})
        assert inst.texts(FMI2_ERROR) == [], messages_text(inst)
        if alpha_deg == 4.0:  # what the FMU derived from the table (src/polar.rs)
            assert any("60 rows" in t and "lift slope 0.11000/deg" in t and "zero-lift angle -2.000 deg" in t
                       for t in inst.texts()), messages_text(inst)
        for _ in range(1000):  # 1 s at constant pitch: every state has settled
            inst.step(1e-3)
        cl, cm, cd = inst.get_reals(["CL", "CM", "CD"])
        row = truth[truth[:, 0] == alpha_deg][0]
        czl = 0.11 * (alpha_deg + 2.0)
        assert cl == pytest.approx(row[1] + (c0 - 1.0) * czl, abs=1e-6), (alpha_deg, cl, row)
        assert cd == pytest.approx(row[2], abs=1e-6) and cm == pytest.approx(row[3], abs=1e-6), (cd, cm, row)
