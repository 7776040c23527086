"""dynstall.cosim (formerly scripts/dscosim): a fixed-step FMI 2.0 co-simulation master on fmpy (explicit Gauss–Seidel and
implicit coupling with FMU-state rollback), response analysis, and the aeroelastic case of
Laxman & Venkatesan (2007), Section III.B, built from this repository's FMUs.

Modules: `master` (the master), `analysis` (harmonics, period, spectra, Lyapunov),
`aeroelastic` (the paper's case and the monolithic cross-check), `model_exchange` (the case with
both FMUs in Model Exchange, one integrator), `paper` (the paper's tables),
`cli` (scripts/aeroelastic, console script dynstall-aeroelastic), `study` (the measurements of
docs/aeroelastic.md, console script dynstall-aeroelastic-study).
"""

from .master import CoSimulation, CoSimulationError, Connection, Fmu, Result, connect, run

__all__ = ["CoSimulation", "CoSimulationError", "Connection", "Fmu", "Result", "connect", "run"]
