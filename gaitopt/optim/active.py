"""What limits a gait: the active constraints at the optimum and what each one costs.

IPOPT's multipliers are the sensitivities of the optimal objective to the bounds
(df*/db = -lambda for CasADi's sign convention). The objective's speed terms are in units of
:data:`gaitopt.optim.terms.V_REF`, so ``V_REF * lambda`` is the speed (m/s along the heading,
exactly so for a fastest gait without regularisation; the speed-equivalent of the objective
otherwise) gained per unit the bound moves; dividing by a block's scale puts it in the
user's units (V, A, rpm, deg, s, m/s). A block's rows share one limit, so their
multipliers add up; a gait bound (tp, Am, Om) is reported under the limit that set it, and a
block and a bound of the same name (the minimum sprawl, when Am = 0) are merged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from gaitopt import model
from gaitopt.core.robot import RobotParams
from gaitopt.optim.limits import DEG, Limits
from gaitopt.optim.terms import V_REF, Block, Rows

#: Relative distance (NLP units) within which a row or a variable sits on its bound.
ACTIVE_TOL = 1e-6
#: Gait parameters' user units and scales (user units per SI unit).
GAIT_UNITS = {"Am": ("deg", 1 / DEG), "Om": ("deg", 1 / DEG), "phim": ("deg", 1 / DEG),
              "tp": ("s", 1.0)}


@dataclass
class ActiveConstraint:
    """One constraint on its bound at the optimum.

    Attributes
    ----------
    name : str
        Identifier: a constraint block (``"arm_motor_voltage"``) or the limit that set a gait
        bound (``"tp_min"``, ``"sprawl_min"``, ``"claw close time"``, ...).
    label : str
        Human name.
    value, bound : float
        The constrained quantity at the optimum and its limit, in ``unit``.
    sensitivity : float
        Speed gained per unit the limit is raised, m/s per ``unit`` (negative: raising the
        limit costs speed, e.g. a larger minimum period).
    unit : str
        Unit of value and bound.
    gain_unit : str
        What the sensitivity measures: ``"m/s"`` (speed gained) for the speed objectives,
        ``"J/m saved"`` or ``"N saved"`` for the energy and wall-force objectives.
    """

    name: str
    label: str
    value: float
    bound: float
    sensitivity: float
    unit: str
    gain_unit: str = "m/s"

    def to_dict(self) -> dict[str, Any]:
        """The JSON object: name, label, value, bound, sensitivity (m/s per unit), unit."""
        return {"name": self.name, "label": self.label, "value": self.value,
                "bound": self.bound, "sensitivity": self.sensitivity, "unit": self.unit,
                "sensitivity_unit": f"{self.gain_unit} per {self.unit}"}

    def text(self) -> str:
        """E.g. ``"arm motor voltage 21.6 V (+0.012 m/s per +10 %)"``."""
        if self.bound != 0 and math.isfinite(self.bound):
            step, what = 0.1 * abs(self.bound), "+10 %"
        else:
            step, what = 1.0, f"+1 {self.unit}"
        return (f"{self.label} {self.bound:.4g} {self.unit} "
                f"({self.sensitivity * step:+.2g} {self.gain_unit} per {what})")


def _on_bound(v: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.isfinite(b) & (np.abs(v - b) <= ACTIVE_TOL * np.maximum(1.0, np.abs(b)))


def active_constraints(g: np.ndarray, lam_g: np.ndarray, lbg: np.ndarray, ubg: np.ndarray,
                       rows: Rows, blocks: tuple[Block, ...], z: np.ndarray,
                       lam_x: np.ndarray, lbx: np.ndarray, ubx: np.ndarray, lim: Limits,
                       robot: RobotParams) -> list[ActiveConstraint]:
    """The active inequality constraints and gait bounds, costliest first.

    Parameters
    ----------
    g, lam_g, lbg, ubg : ndarray
        Constraint values, IPOPT's multipliers and the bounds at the optimum (NLP units).
    rows, blocks : Rows, tuple of Block
        Where each block's rows are.
    z, lam_x, lbx, ubx : ndarray
        Decision variables (the gait first), their multipliers and bounds.
    lim : Limits
        Bounds of the solve (names of the limits that set the gait bounds).
    robot : RobotParams
        Scales to the user's units.
    """
    found: dict[str, ActiveConstraint] = {}

    def add(item: ActiveConstraint) -> None:
        if item.name in found:
            found[item.name].sensitivity += item.sensitivity
        else:
            found[item.name] = item

    for b in blocks:
        if b.target or not b.limit:
            continue  # the problem's targets and the orbit itself are not limits
        sl = rows.slices[b.name]
        v, lam, lo, hi = g[sl], lam_g[sl], lbg[sl], ubg[sl]
        at_hi, at_lo = _on_bound(v, hi), _on_bound(v, lo)
        if not (at_hi.any() or at_lo.any()):
            continue
        scale = b.scale(robot)
        # the limit L moves the upper bounds (and, for a magnitude, the lower ones the other way)
        sign_lo = -1.0 if b.symmetric else 1.0
        dS_dL = V_REF * (lam[at_hi].sum() + sign_lo * lam[at_lo].sum())
        if at_hi.any():
            value, bound = float(np.max(v[at_hi])), float(hi[at_hi][0])
        else:
            value, bound = float(np.min(v[at_lo])), float(lo[at_lo][0])
        if b.symmetric:
            value, bound = float(np.max(np.abs(v))), abs(bound)
        add(ActiveConstraint(b.name, b.label, value * scale, bound * scale, dS_dL / scale,
                             b.unit))
    for name in model.GAIT_NAMES:
        i = model.INDEX[name]
        unit, scale = GAIT_UNITS[name]
        for side, bnd in (("lo", lbx[i]), ("hi", ubx[i])):
            if not _on_bound(np.array([z[i]]), np.array([bnd]))[0]:
                continue
            if name == "Am" and side == "lo" and bnd == 0:
                continue  # Am >= 0 is what an amplitude is, not a limit (no swing)
            by = lim.by.get(f"{name}_{side}", "problem bounds")
            label = by if by != "problem bounds" else f"problem bound on {name}"
            add(ActiveConstraint(by, label, float(z[i] * scale), float(bnd * scale),
                                 float(V_REF * lam_x[i] / scale), unit))
    return sorted(found.values(), key=lambda a: -abs(a.sensitivity * (a.bound or 1.0)))
