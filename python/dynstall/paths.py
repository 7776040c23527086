"""Where the repository's files are.

The package is installed editable from python/ in the repository (scripts/setup-venv), so the
repository root is two folders above this file. Installed elsewhere (a copy without the
repository around it), the current directory stands in for the root."""

from __future__ import annotations

import pathlib


def _repository_root() -> pathlib.Path:
    here = pathlib.Path(__file__).resolve().parents[2]
    if (here / "modelDescription").is_dir() and (here / "Cargo.toml").is_file():
        return here
    return pathlib.Path.cwd()


REPO = _repository_root()
#: where scripts/build-fmu writes the packaged FMUs
FMU_DIR = REPO / "target" / "fmu"
DEFAULT_FMU = FMU_DIR / "DynamicStall.fmu"
