"""Converts an OpenFAST/AeroDyn airfoil file (AirfoilInfo format) into the static-polar CSV
that the DynamicStall FMU reads with airfoil = table (header alpha_deg,cl,cd,cm; `#` comments).

    scripts/aerodyn2csv AIRFOIL.dat [-o POLAR.csv] [--table N] [--alpha-range LO:HI]
                        [--col-alpha 1 --col-cl 2 --col-cd 3 --col-cm 4]

The file is read by the openfast-io package (InputReader_OpenFAST.read_AeroDynPolar, the reader
OpenFAST's own Python tools use), not by a parser of ours. Every value of the chosen table is
written unchanged (shortest round-trip decimal), so the CSV holds exactly the file's numbers.
A file it cannot read, or a table the FMU would refuse (angles not strictly increasing or outside
-180..180 deg, values not finite, fewer than 5 rows), stops the conversion with a message that
names the file and, where openfast-io was reading a line, that line.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.metadata
import math
import os
import sys
from dataclasses import dataclass, field

from .cli import ArgumentParser

# The FMU's own limits (src/polar.rs): fewest rows, largest |alpha|.
MIN_ROWS = 5
MAX_ABS_ALPHA_DEG = 180.0


class ConversionError(Exception):
    """A file that cannot be converted; the message says which file and why."""


@dataclass
class AirfoilTable:
    """One table of an AeroDyn airfoil file."""

    source: str
    table: int  # 1-based
    n_tables: int
    reynolds: float | None
    user_prop: float | None
    alpha_deg: list[float]
    cl: list[float]
    cd: list[float]
    cm: list[float]
    notes: list[str] = field(default_factory=list)


def openfast_io_version() -> str:
    try:
        return importlib.metadata.version("openfast-io")
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


class _LineTracker:
    """Stands in for openfast-io's `readline_filterComments` while one file is read.

    openfast-io 5.0.0's helper skips blank and `!` lines with `while True` and loops forever
    at the end of a file (readline() then keeps returning ""), so a truncated file would hang.
    This replacement does the same filtering, raises at the end of the file instead, and
    remembers the last line read so that errors can name it."""

    def __init__(self):
        self.line_no = 0
        self.text = ""

    def __call__(self, f):
        while True:
            raw = f.readline()
            if raw == "":
                raise ConversionError("the file ends before the airfoil table does (truncated, or not an "
                                      "AeroDyn airfoil file)")
            self.line_no += 1
            line = raw.strip()
            if line and line[0] != "!":
                self.text = line
                return line


@contextlib.contextmanager
def _tracked_reader():
    from openfast_io import FAST_reader

    original = FAST_reader.readline_filterComments
    tracker = _LineTracker()
    FAST_reader.readline_filterComments = tracker
    try:
        yield FAST_reader, tracker
    finally:
        FAST_reader.readline_filterComments = original


def read_airfoil_file(path: str, table: int = 1, columns: tuple[int, int, int, int] = (1, 2, 3, 4)) -> AirfoilTable:
    """Reads table `table` (1-based) of the AeroDyn airfoil file `path` with openfast-io.

    `columns` are AeroDyn's InCol_Alfa, InCol_Cl, InCol_Cd, InCol_Cm (1-based; InCol_Cm = 0 when
    the file has no moment column, which then is written as 0 with a note)."""
    if not os.path.isfile(path):
        raise ConversionError(f"{path}: no such file")
    col_alpha, col_cl, col_cd, col_cm = columns
    if min(col_alpha, col_cl, col_cd) < 1 or col_cm < 0:
        raise ConversionError(f"columns {columns}: alpha, cl and cd need a column number >= 1, cm >= 0")
    try:
        with _tracked_reader() as (fast_reader, tracker):
            reader = fast_reader.InputReader_OpenFAST()
            ad = reader.fst_vt["AeroDyn"]
            ad.update(NumAFfiles=1, AFNames=[path], InCol_Alfa=col_alpha, InCol_Cl=col_cl, InCol_Cd=col_cd,
                      InCol_Cm=col_cm, InCol_Cpmin=0)
            try:
                reader.read_AeroDynPolar()
            except ConversionError as e:
                raise ConversionError(f"{path}: {e}") from None
            except UnicodeDecodeError:
                raise ConversionError(f"{path}: not a text file") from None
            except Exception as e:  # openfast-io reports misreads as whatever Python raised
                where = f"line {tracker.line_no} (`{tracker.text[:60]}`)" if tracker.line_no else "its first line"
                raise ConversionError(
                    f"{path}: openfast-io {openfast_io_version()} could not read it as an AeroDyn airfoil file "
                    f"at {where}: {type(e).__name__}: {e}") from None
    except ModuleNotFoundError as e:
        raise ConversionError(f"the openfast-io package is not installed ({e}); run scripts/setup-venv") from None
    tables = ad["af_data"][0]
    if not (1 <= table <= len(tables)):
        raise ConversionError(f"{path}: table {table} asked for, the file has {len(tables)} (NumTabs)")
    t = tables[table - 1]
    return _checked_table(path, table, len(tables), t, col_cm)


def _number(value):
    return value if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def _checked_table(path: str, table: int, n_tables: int, t: dict, col_cm: int) -> AirfoilTable:
    n = t.get("NumAlf")
    if not isinstance(n, int) or n < 0:
        raise ConversionError(f"{path}, table {table}: NumAlf = {n!r} is not a row count")
    alpha, cl, cd = t["Alpha"], t["Cl"], t["Cd"]
    notes = []
    if col_cm == 0:
        cm = [0.0] * n
        notes.append("the file has no Cm column (InCol_Cm = 0): cm written as 0")
    else:
        cm = t["Cm"]
    if n < MIN_ROWS:
        raise ConversionError(f"{path}, table {table}: {n} rows (NumAlf); the FMU needs at least {MIN_ROWS}")
    for i in range(n):
        row = (alpha[i], cl[i], cd[i], cm[i])
        if not all(isinstance(v, float) and math.isfinite(v) for v in row):
            raise ConversionError(f"{path}, table {table}, row {i + 1}: values {row} are not all finite numbers")
        if abs(alpha[i]) > MAX_ABS_ALPHA_DEG:
            raise ConversionError(f"{path}, table {table}, row {i + 1}: alpha = {alpha[i]} deg is outside -180..180")
        if i > 0 and not alpha[i] > alpha[i - 1]:
            raise ConversionError(
                f"{path}, table {table}, row {i + 1}: alpha = {alpha[i]} deg does not increase (previous "
                f"{alpha[i - 1]}); the FMU needs strictly increasing angles")
    return AirfoilTable(path, table, n_tables, _number(t.get("Re")), _number(t.get("UserProp")),
                        list(alpha), list(cl), list(cd), list(cm), notes)


def restrict(t: AirfoilTable, lo: float, hi: float) -> AirfoilTable:
    """The rows with lo <= alpha <= hi."""
    keep = [i for i, a in enumerate(t.alpha_deg) if lo <= a <= hi]
    if len(keep) < MIN_ROWS:
        raise ConversionError(f"{t.source}: {len(keep)} rows within {lo}..{hi} deg; the FMU needs at least {MIN_ROWS}")
    pick = lambda xs: [xs[i] for i in keep]
    return AirfoilTable(t.source, t.table, t.n_tables, t.reynolds, t.user_prop, pick(t.alpha_deg), pick(t.cl),
                        pick(t.cd), pick(t.cm), t.notes + [f"rows restricted to {lo:g}..{hi:g} deg"])


def to_csv_text(t: AirfoilTable) -> str:
    lines = [f"# static polar converted from {os.path.basename(t.source)} by scripts/aerodyn2csv "
             f"(read with openfast-io {openfast_io_version()})",
             f"# table {t.table} of {t.n_tables}"
             + (f", Re = {t.reynolds / 1e6:g} million" if t.reynolds is not None else "")
             + (f", UserProp = {t.user_prop:g}" if t.user_prop is not None else "")
             + f", {len(t.alpha_deg)} rows"]
    lines += [f"# note: {n}" for n in t.notes]
    lines.append("alpha_deg,cl,cd,cm")
    lines += [f"{a!r},{l!r},{d!r},{m!r}" for a, l, d, m in zip(t.alpha_deg, t.cl, t.cd, t.cm)]
    return "\n".join(lines) + "\n"


def convert(source: str, out: str, table: int = 1, columns=(1, 2, 3, 4), alpha_range=None) -> AirfoilTable:
    """Reads `source`, writes the CSV `out`; returns the table written."""
    t = read_airfoil_file(source, table, columns)
    if alpha_range is not None:
        t = restrict(t, *alpha_range)
    text = to_csv_text(t)
    os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
    with open(out, "w") as f:
        f.write(text)
    return t


def _range(text: str):
    try:
        lo, hi = (float(x) for x in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r}: expected LO:HI in degrees, e.g. -30:30") from None
    if not lo < hi:
        raise argparse.ArgumentTypeError(f"{text!r}: LO must be below HI")
    return lo, hi


def main(argv=None) -> int:
    ap = ArgumentParser(
        prog="dynstall-aerodyn2csv",
        description="Convert an OpenFAST/AeroDyn airfoil file into the polar CSV of airfoil=table "
                    "(read with openfast-io).",
        epilog="Use the CSV with the FMU parameters airfoil = table (3) and polar_file = its absolute path "
               "(or its name, if you put it into the FMU's resources/). See docs/airfoils.md.")
    ap.add_argument("airfoil_file", help="AeroDyn airfoil file (AirfoilInfo format, e.g. DU40_A17.dat)")
    ap.add_argument("-o", "--out", help="CSV to write (default: the input's name with .csv)")
    ap.add_argument("--table", type=int, default=1, help="which table of a multi-table file (1-based, >= 1)")
    ap.add_argument("--alpha-range", type=_range, metavar="LO:HI",
                    help="keep only the rows with LO <= alpha <= HI deg, written --alpha-range=-30:30 (default: all)")
    ap.add_argument("--col-alpha", type=int, default=1, help="column of alpha (AeroDyn InCol_Alfa; 1-based)")
    ap.add_argument("--col-cl", type=int, default=2, help="column of Cl (InCol_Cl; 1-based)")
    ap.add_argument("--col-cd", type=int, default=3, help="column of Cd (InCol_Cd; 1-based)")
    ap.add_argument("--col-cm", type=int, default=4, help="column of Cm (InCol_Cm; 1-based; 0 = none, written as 0)")
    args = ap.parse_args(argv)
    ap.check_at_least("--table", args.table, 1)
    for option, value in (("--col-alpha", args.col_alpha), ("--col-cl", args.col_cl), ("--col-cd", args.col_cd)):
        ap.check_at_least(option, value, 1, "columns count from 1")
    ap.check_at_least("--col-cm", args.col_cm, 0, "0 = no Cm column")
    ap.arguments_checked()
    if not os.path.isfile(args.airfoil_file):
        ap.bad("airfoil_file", f"{args.airfoil_file}: no such file")
    out = args.out or os.path.splitext(args.airfoil_file)[0] + ".csv"
    ap.check_output("--out", out)
    try:
        t = convert(args.airfoil_file, out, args.table, (args.col_alpha, args.col_cl, args.col_cd, args.col_cm),
                    args.alpha_range)
    except ConversionError as e:
        print(f"{ap.prog}: {e}", file=sys.stderr)
        return 1
    for n in t.notes:
        print(f"{ap.prog}: note: {n}", file=sys.stderr)
    print(f"{ap.prog}: {len(t.alpha_deg)} rows, alpha {t.alpha_deg[0]:g}..{t.alpha_deg[-1]:g} deg "
          f"(table {t.table} of {t.n_tables})", file=sys.stderr)
    print(out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
