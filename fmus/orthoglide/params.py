"""Orthoglide model parameters: one documented set, in SI units.

The geometry follows the paper's eq. (1) with the convention D6 = 0, a = D4, which puts
every actuated joint at q = 0 when the platform is at the isotropic pose X = (0, 0, a).

No identified parameter set of the Orthoglide was found in public material. Every value
marked ASSUMPTION below is a plausible choice for a machine of this size (see
``shared/notes/orthoglide.md``), not a measurement. The plant always uses these values;
a controller gets its own copy, perturbed by :func:`perturbed` to model identification
errors.

The numba kernels read parameters from a flat float64 array whose layout is
:data:`FIELDS` (``Params.to_array``); the index constants below are that layout.
"""
from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field, fields

import numpy as np


def _p(default: float, unit: str, description: str, kind: str) -> float:
    """A dataclass field carrying its unit, description and kind (geometric/dynamic/other)."""
    return field(default=default, metadata={"unit": unit, "description": description, "kind": kind})


@dataclass(frozen=True)
class Params:
    """Physical parameters of the Orthoglide (SI units)."""

    # --- geometry (eq. 1) -------------------------------------------------------------
    D4: float = _p(0.310, "m", "parallelogram bar length (Chablat and Wenger design: L = 310 mm)",
                   "geometric")
    D6: float = _p(0.0, "m", "joint offset of eq. (1); convention D6 = 0", "geometric")
    a: float = _p(0.310, "m", "offset of legs 2 and 3 in eq. (1); convention a = D4 puts q = 0 "
                  "at the isotropic pose", "geometric")
    # --- masses and inertias (ASSUMPTION: plausible values, not identified) -----------
    m_platform: float = _p(1.5, "kg", "platform (end-effector) mass, ASSUMPTION", "dynamic")
    m_carriage: float = _p(2.0, "kg", "mass of one carriage (prismatic slider), ASSUMPTION",
                           "dynamic")
    J_rotor: float = _p(1.3e-4, "kg.m2", "motor rotor plus screw inertia of one axis, ASSUMPTION",
                        "dynamic")
    lead: float = _p(0.02, "m", "ball-screw lead (m per revolution); reflects J_rotor as a "
                     "mass J_rotor*(2*pi/lead)^2 on the carriage, ASSUMPTION", "other")
    m_bar: float = _p(1.0, "kg", "mass of one parallelogram (both bars), ASSUMPTION", "dynamic")
    I_bar: float = _p(1.0 * 0.310 ** 2 / 12.0, "kg.m2",
                      "inertia of one parallelogram about its centre of mass, perpendicular to "
                      "the bars (slender rods: m_bar*D4^2/12), ASSUMPTION", "dynamic")
    c_bar: float = _p(0.5, "1", "position of the parallelogram's centre of mass along the bars, "
                      "as a fraction of D4 from the carriage end, ASSUMPTION", "other")
    # --- actuated-joint friction (ASSUMPTION) -----------------------------------------
    f_viscous: float = _p(30.0, "N.s/m", "viscous friction coefficient of each actuated joint, "
                          "ASSUMPTION", "dynamic")
    f_coulomb: float = _p(25.0, "N", "Coulomb friction force of each actuated joint, ASSUMPTION",
                          "dynamic")
    v_coulomb: float = _p(1.0e-3, "m/s", "velocity scale of the smooth Coulomb law "
                          "f_coulomb*tanh(qdot/v_coulomb); 0 gives the discontinuous sign law",
                          "other")
    # --- gravity (ASSUMPTION: Z vertical) -------------------------------------------------
    gx: float = _p(0.0, "m/s2", "gravity acceleration, X component", "other")
    gy: float = _p(0.0, "m/s2", "gravity acceleration, Y component", "other")
    gz: float = _p(-9.81, "m/s2", "gravity acceleration, Z component (Z vertical, ASSUMPTION)",
                   "other")

    @property
    def m_carriage_eff(self) -> float:
        """Carriage mass plus the reflected rotor inertia, kg."""
        return self.m_carriage + self.J_rotor * (2.0 * math.pi / self.lead) ** 2

    @property
    def isotropic_pose(self) -> np.ndarray:
        """The isotropic pose X = (0, 0, a), m, where D_inv is a permutation matrix."""
        return np.array([0.0, 0.0, self.a])

    def to_array(self) -> np.ndarray:
        """The flat float64 layout the numba kernels read (order of :data:`FIELDS`)."""
        return np.array([getattr(self, n) for n in FIELDS], dtype=np.float64)

    def replace(self, **changes: float) -> "Params":
        """A copy with some values changed (unknown names raise TypeError)."""
        return dataclasses.replace(self, **changes)


FIELDS: tuple[str, ...] = tuple(f.name for f in fields(Params))
INDEX: dict[str, int] = {name: i for i, name in enumerate(FIELDS)}
META: dict[str, dict] = {f.name: dict(f.metadata) for f in fields(Params)}

#: identification levels of the paper: (geometric error in m, relative dynamic error)
IDENTIFICATION_LEVELS: dict[str, tuple[float, float]] = {
    "exact": (0.0, 0.0),
    "accurate": (10e-6, 0.01),
    "classical": (100e-6, 0.10),
}


def perturbed(true: Params, geometric_error: float, dynamic_error: float,
              rng: np.random.Generator, distribution: str = "sign") -> Params:
    """The parameter set of a controller whose identification is imperfect.

    Every geometric parameter (kind ``geometric``: D4, D6, a) gets an absolute error of
    size ``geometric_error`` (m); every dynamic one (masses, inertias, friction
    coefficients) a relative error of size ``dynamic_error``. ``distribution`` says how
    the size is used: ``sign`` (the full size with a random sign, the reading of the
    paper's "uncertainty fixed at 100 um / 10 %"), ``uniform`` (uniform in [-size, size])
    or ``normal`` (standard deviation = size). Draws come from ``rng`` in field order, so a
    seed gives one parameter set.
    """
    def draw(size: float) -> float:
        if distribution == "sign":
            return size * (1.0 if rng.random() < 0.5 else -1.0)
        if distribution == "uniform":
            return size * (2.0 * rng.random() - 1.0)
        if distribution == "normal":
            return size * rng.standard_normal()
        raise ValueError(f"distribution: expected sign, uniform or normal instead of {distribution!r}")

    changes = {}
    for name in FIELDS:
        kind = META[name]["kind"]
        value = getattr(true, name)
        if kind == "geometric":
            changes[name] = value + draw(geometric_error)
        elif kind == "dynamic":
            changes[name] = value * (1.0 + draw(dynamic_error))
    return true.replace(**changes)
