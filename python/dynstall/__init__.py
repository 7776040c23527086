"""dynstall: the Python tools of the DynamicStall FMU.

Modules:
  fmu        load a packaged FMU once and make FMU2Slave instances with a recording logger
             and typed get/set by variable name (the one FMU-loading helper)
  motion     prescribed motions with exact analytic rates, and stepping an instance through them
  cases      the validation cases of the paper's Section III.A and Theodorsen's theory
  cli        the shared command-line conventions (one-line errors, exit codes, progress)
  cosim      the co-simulation master and the paper's aeroelastic case (Section III.B)
  demo, identify, validate, aerodyn2csv, polar, bench_fmpy, bench_report: the command lines
  (console scripts dynstall-*, behind the thin wrappers in scripts/)
"""

from .paths import REPO, FMU_DIR, DEFAULT_FMU

__all__ = ["REPO", "FMU_DIR", "DEFAULT_FMU"]
