"""The two builds in each FMU give the same bits (docs/performance.md, "Two builds in one FMU").

scripts/build-fmu packages the library twice: for any x86-64 CPU, as
binaries/<platform>/libdynamic_stall-<hash>.so, and for x86-64-v3 (AVX2, FMA, BMI2) under
binaries/<platform>/glibc-hwcaps/x86-64-v3/; the FMU's <ID>.so is a front library that depends
on that name, and the dynamic loader takes the v3 build on a CPU that has v3.

Truth: the project's rule that results are bit-identical through refactors and across every
interface of a model (docs/contract.md) — here, the reference hashes of tests/data/bit_identity.json
(written by the FMUs of commit b8bbc83), which the archives as packaged (the v3 build, on this
machine) must meet in test_bit_identity.py, and which the same archives without the v3 build (so
that the loader can only take the other one) must meet too, in a process of their own: two builds
of one library name cannot both be loaded in one process.
"""

from __future__ import annotations

import os
import pathlib
import subprocess
import sys
import zipfile

import pytest

REPO = pathlib.Path(__file__).resolve().parents[2]
FMU_DIR = REPO / "target" / "fmu"
V3 = "/glibc-hwcaps/x86-64-v3/"


def cpu_has_v3() -> bool:
    """What the dynamic loader says of this CPU (the test it applies to glibc-hwcaps)."""
    run = subprocess.run(["/lib64/ld-linux-x86-64.so.2", "--help"], capture_output=True, text=True)
    return "x86-64-v3 (supported" in run.stdout


def without_v3(source: pathlib.Path, target: pathlib.Path) -> int:
    """Copies the archive leaving out the v3 build; returns how many entries were left out."""
    left_out = 0
    with zipfile.ZipFile(source) as z, zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as out:
        for info in z.infolist():
            if V3 in "/" + info.filename:
                left_out += 1
            else:
                out.writestr(info, z.read(info))
    return left_out


def test_the_build_for_any_cpu_gives_the_reference_bits(tmp_path):
    fmus = sorted(FMU_DIR.glob("*.fmu"))
    assert fmus, f"no FMU in {FMU_DIR}: build them with scripts/build-fmu"
    left_out = sum(without_v3(f, tmp_path / f.name) for f in fmus)
    if left_out == 0:
        pytest.skip("the FMUs carry no x86-64-v3 build (scripts/build-fmu: this CPU lacks v3)")
    run = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                          str(REPO / "tests" / "python" / "test_bit_identity.py")],
                         env={**os.environ, "BIT_IDENTITY_FMU_DIR": str(tmp_path)},
                         capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert run.returncode == 0 and " passed" in run.stdout, run.stdout + run.stderr


LOADED = """
import sys
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave
path = sys.argv[1]
md = read_model_description(path)
fmu = FMU2Slave(guid=md.guid, unzipDirectory=extract(path), modelIdentifier="DynamicStall", instanceName="which")
fmu.instantiate()
print("\\n".join(sorted({line.split()[-1] for line in open("/proc/self/maps") if "libdynamic_stall-" in line})))
fmu.freeInstance()
"""


def test_the_loader_takes_the_build_this_cpu_runs_best(tmp_path):
    fmu = FMU_DIR / "DynamicStall.fmu"
    assert fmu.is_file(), f"{fmu} not found: build it with scripts/build-fmu"
    with zipfile.ZipFile(fmu) as z:
        has_v3 = any(V3 in "/" + n for n in z.namelist())
    loaded = subprocess.run([sys.executable, "-c", LOADED, str(fmu)], capture_output=True, text=True,
                            timeout=120, cwd=tmp_path)
    assert loaded.returncode == 0, loaded.stderr
    paths = loaded.stdout.split()
    assert len(paths) == 1, f"expected one libdynamic_stall-<hash>.so mapped, got {paths}"
    assert (V3 in paths[0]) == (has_v3 and cpu_has_v3()), paths[0]
