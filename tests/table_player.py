"""Independent open-loop player of a setpoint table: the table's columns alone drive the model.

Written from ``shared/spec/model.md`` (sections 3, 5, 6, 7) and the table's documented
columns, sharing no code with gaitopt: the hand-COM distance and hand angle (eqs. 1, 4) of
the table's arm lengths ``u_L``, ``u_R`` and sprawl ``theta_m`` are interpolated by cubic
splines (their time derivatives are the splines'), the stance ODE (eqs. 5-8) is integrated
by RK4 on the table's ticks, and a hand switch (eqs. 9-11) happens where the grabbing hand's
claw column rises (0 -> 1). The climb starts at the
table's first row, at rest, upright, the left hand at the origin (section 7).
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
from scipy.interpolate import CubicSpline


def read_table(path: str | Path) -> dict[str, np.ndarray]:
    """The table's columns by name (floats)."""
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    head = rows[0]
    data = np.array(rows[1:], dtype=float)
    return {name: data[:, i] for i, name in enumerate(head)}


def _geometry(u: np.ndarray, thm: np.ndarray, a: float, alpha: float):
    r = np.sqrt(a**2 + u**2 - 2 * a * u * np.cos(thm + alpha + math.pi / 2))  # (1)
    psi = np.arccos((u**2 + r**2 - a**2) / (2 * u * r))  # (4)
    return r, psi


def play(path: str | Path, phys) -> dict[str, np.ndarray]:
    """Play a table open loop.

    Parameters
    ----------
    path : path of the table CSV.
    phys : object with m, Rg, a, alpha, F, C, eps, g (SI).

    Returns
    -------
    dict
        ``footholds`` (k + 1, 2) m (the first, then one per switch), ``switch_t`` (k,) s.

    The stance ODE is integrated by classical RK4 with one step per table tick (the
    prescribed terms at the ticks and their midpoints from the splines); a switch is made at
    the tick where the grabbing hand's claw column rises.
    """
    cols = read_table(path)
    t = cols["t"]
    rL, psiL = _geometry(cols["u_L"], cols["theta_m"], phys.a, phys.alpha)
    rR, psiR = _geometry(cols["u_R"], cols["theta_m"], phys.a, phys.alpha)
    S = CubicSpline(t, np.vstack([rL, rR, psiL, psiR, cols["theta_m"]]).T)
    D1, D2 = S.derivative(), S.derivative(2)
    tt = np.concatenate([t, (t[:-1] + t[1:]) / 2])
    v, d1, d2 = S(tt), D1(tt), D2(tt)
    n = len(t)
    # per side (0 left, 1 right): r, r_dot, drive = side Rg^2 (psi_dd + theta_m_dd), at the
    # ticks [:n] and the midpoints [n:]
    coef = [np.vstack([v[:, 0], d1[:, 0], +phys.Rg**2 * (d2[:, 2] + d2[:, 4])]),
            np.vstack([v[:, 1], d1[:, 1], -phys.Rg**2 * (d2[:, 3] + d2[:, 4])])]

    def f(x: np.ndarray, c: np.ndarray) -> np.ndarray:
        r, rd, drive = c
        th, thd = x
        speed = math.sqrt(rd**2 + r**2 * thd**2 + phys.eps**2)
        f_res = -phys.F * r * thd / speed - phys.C * r * thd  # (7), (8)
        thdd = (drive + r * f_res / phys.m - 2 * r * rd * thd
                - phys.g * r * math.cos(th)) / (r**2 + phys.Rg**2)  # (5), (6)
        return np.array([thd, thdd])

    claws = np.vstack([cols["claw_L"], cols["claw_R"]])
    side, hand = 1, np.zeros(2)
    x = np.array([v[0, 2] + v[0, 4] - math.pi / 2, 0.0])  # upright at rest (section 7)
    feet, switch_t = [hand.copy()], []
    for k in range(n - 1):
        a = 0 if side == 1 else 1
        c0, cm, c1 = coef[a][:, k], coef[a][:, n + k], coef[a][:, k + 1]
        h = t[k + 1] - t[k]
        k1 = f(x, c0)
        k2 = f(x + h / 2 * k1, cm)
        k3 = f(x + h / 2 * k2, cm)
        k4 = f(x + h * k3, c1)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        grab = 1 - a  # the other hand
        if claws[grab, k + 1] > claws[grab, k]:  # its claw closes: the switch (eqs. 9-12)
            th_f, thd_f = x
            r_o, rd_o, r_n = v[k + 1, a], d1[k + 1, a], v[k + 1, grab]
            psi_sum = v[k + 1, 2] + v[k + 1, 3]
            th_i = th_f - side * (2 * v[k + 1, 4] + psi_sum)  # (10)
            thd_i = (rd_o * math.sin(th_f - th_i)
                     + r_o * thd_f * math.cos(th_f - th_i)) / r_n  # (11)
            hand = hand + r_o * np.array([math.cos(th_f), math.sin(th_f)]) \
                - r_n * np.array([math.cos(th_i), math.sin(th_i)])  # (9)
            feet.append(hand.copy())
            switch_t.append(float(t[k + 1]))
            x, side = np.array([th_i, thd_i]), -side
    return {"footholds": np.array(feet), "switch_t": np.array(switch_t)}


def steady_velocity(run: dict[str, np.ndarray], strides: int) -> np.ndarray:
    """Foothold displacement over the last ``strides`` whole strides over their time, m/s."""
    fh, ts = run["footholds"], run["switch_t"]
    k = len(ts) - len(ts) % 2  # whole strides: end on a left grab
    return (fh[k] - fh[k - 2 * strides]) / (ts[k - 1] - ts[k - 1 - 2 * strides])
