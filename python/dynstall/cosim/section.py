"""The typical section of the paper's Section III.B (Laxman & Venkatesan 2007), as numbers:
what the command line needs to check its arguments before anything heavy is imported.
AirfoilSection's start values are the same (modelDescription/AirfoilSection/modelDescription.xml)."""

from __future__ import annotations

import math

SEMICHORD_M = 0.209
#: the paper's integration step, s
STEP_S = 0.00314
#: the section's mass and inertia per span (AirfoilSection's start values)
MASS_KG = 7.95
INERTIA_KGM2 = 0.115


def cg_offset_limit(mass: float = MASS_KG, inertia: float = INERTIA_KGM2, semichord: float = SEMICHORD_M) -> float:
    """The largest |cg_offset| (fraction of the chord 2b) for which the section's mass matrix
    [[m, S], [S, I]], S = m·cg_offset·2b (Eq. 24), is positive definite: S² < m·I, i.e.
    |cg_offset| < √(m I) / (m 2b) (0.2877 for the paper's section)."""
    return math.sqrt(mass * inertia) / (mass * 2.0 * semichord)


def cg_offset_is_definite(cg_offset: float, mass: float = MASS_KG, inertia: float = INERTIA_KGM2,
                          semichord: float = SEMICHORD_M) -> bool:
    """Whether the mass matrix is positive definite, with the margin AirfoilSection applies
    (m I − S² > 1e-12 m I)."""
    s = mass * cg_offset * 2.0 * semichord
    return math.isfinite(cg_offset) and mass * inertia - s * s > 1e-12 * mass * inertia
