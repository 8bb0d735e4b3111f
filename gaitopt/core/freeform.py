"""Free-form gaits: the motors' profiles over the stride phase as finite Fourier series.

The sinusoidal gait (eqs. 13, 14) swings the sprawl as one sine and turns both cranks at a
constant rate. A free-form gait lets both profiles be any smooth periodic function of the
stride phase sigma = t / tp in [0, 1) (left hand attached on [0, 1/2], right on [1/2, 1]),
written with K harmonics (1 <= K <= :data:`K_MAX`):

    theta_m(sigma) = Om + sum_k a_k cos(2 pi k sigma) + b_k sin(2 pi k sigma)     (sprawl)
    rho_L(sigma)   = 2 pi sigma + sum_k c_k cos(2 pi k sigma) + d_k sin(2 pi k sigma)

rho_L is the left crank's rotation relative to the body (phi_L / N of eq. 15, from its home
value); it makes exactly one turn per stride, and its rate may vary but never reverse. The
right arm plays the left's profile half a stride later, rho_R(sigma) = rho_L(sigma - 1/2)
+ 2 pi = 2 pi sigma + pi + sum_k (-1)^k (c_k cos + d_k sin) (its home is half a turn from
the left's, as in eq. 14). The slider's crank angle is the rotation minus the rail's turn
with the sprawl (eq. 14): c_L = rho_L - (theta_m - Om), c_R = rho_R - (theta_m - Om).

The sinusoidal gait (Am, Om, phim, tp) is the member with a_1 = Am cos phim,
b_1 = -Am sin phim and every other coefficient 0 (:meth:`FreeFormGait.from_sinusoid`,
:meth:`FreeFormGait.to_sinusoid`).

Why harmonics rather than a periodic spline: a finite Fourier series is periodic and
infinitely smooth by construction (no knot conditions to check, every derivative the stance
ODE and the motor model need is exact), its first harmonic is the paper's gait, and K
bounds the bandwidth the motors must follow (a K-th harmonic at tp = 0.6 s is K x 1.7 Hz,
far below the position loop's bandwidth for K <= 8). This module is numeric (numpy); the
CasADi expressions of the same profiles are :mod:`gaitopt.model.freeform`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import fmt
from gaitopt.core.gait import TP_MAX, TP_MIN, Gait, check_sprawl_and_period
from gaitopt.core.robot import RobotParams

#: Largest number of harmonics of a free-form profile (the bound of ``--harmonics``).
K_MAX = 8
#: Phases on which a profile's extremes are searched before Newton refines them.
GRID = 2048
#: Tolerance (rad) within which a free-form gait is a sinusoid (:meth:`to_sinusoid`).
SINUSOID_TOL = 1e-10
_DEG = math.pi / 180
_NAMES = ("sprawl_cos", "sprawl_sin", "crank_cos", "crank_sin")


def series(sigma: Any, cos: np.ndarray, sin: np.ndarray, order: int = 0) -> np.ndarray:
    """The harmonic series sum_k cos_k cos(2 pi k sigma) + sin_k sin(2 pi k sigma) or its
    ``order``-th derivative with respect to sigma (numpy, any shape of sigma)."""
    s = np.asarray(sigma, dtype=float)
    k = np.arange(1, len(cos) + 1)
    arg = 2 * math.pi * np.multiply.outer(s, k)
    w = (2 * math.pi * k) ** order
    # d^n/dx^n of (a cos x + b sin x) cycles through (a, b) -> (b, -a) -> (-a, -b) -> (-b, a)
    a, b = np.asarray(cos, float), np.asarray(sin, float)
    for _ in range(order % 4):
        a, b = b, -a
    return (np.cos(arg) * (w * a) + np.sin(arg) * (w * b)).sum(axis=-1)


def _extreme(f: Any, df: Any, ddf: Any, lowest: bool) -> tuple[float, float]:
    """(value, phase) of the smallest (or largest) value of a smooth periodic f over sigma:
    the best of :data:`GRID` phases, refined by Newton on f' = 0."""
    grid = np.arange(GRID) / GRID
    v = f(grid)
    s = float(grid[np.argmin(v) if lowest else np.argmax(v)])
    for _ in range(20):
        d2 = float(ddf(s))
        if d2 == 0 or (d2 < 0 if lowest else d2 > 0):
            break
        step = float(df(s)) / d2
        s_new = s - step
        if abs(step) > 2 / GRID:
            break
        s = s_new
        if abs(step) < 1e-15:
            break
    val = float(f(s))
    best = float(v.min() if lowest else v.max())
    if (val > best) if lowest else (val < best):
        return best, float(grid[np.argmin(v) if lowest else np.argmax(v)])
    return val, s % 1.0


def profile_extremes(w: np.ndarray) -> dict[str, tuple[float, float]]:
    """The extremes of a profile vector's profiles (no validation: any coefficients).

    ``w`` = (tp, Om, a (K), b (K), c (K), d (K)) (:meth:`FreeFormGait.vector`). Returns name
    -> (value, phase sigma): ``sprawl_min``, ``sprawl_max`` (theta_m, rad),
    ``sprawl_rate_max``, ``sprawl_rate_min`` (d theta_m / d sigma, rad per stride) and
    ``crank_rate_max``, ``crank_rate_min`` (d rho_L / d sigma over its mean 2 pi).
    """
    w = np.asarray(w, dtype=float).ravel()
    k = (len(w) - 2) // 4
    om = w[1]
    a, b, c, d = (w[2 + i * k:2 + (i + 1) * k] for i in range(4))

    def spr(order: int) -> Any:
        return lambda s: series(s, a, b, order) + (om if order == 0 else 0.0)

    def crk(order: int) -> Any:
        return lambda s: (series(s, c, d, order) / (2 * math.pi) + (1.0 if order == 1 else 0.0))

    out = {}
    for name, f, low in (("sprawl_min", 0, True), ("sprawl_max", 0, False),
                         ("sprawl_rate_max", 1, False), ("sprawl_rate_min", 1, True)):
        out[name] = _extreme(spr(f), spr(f + 1), spr(f + 2), lowest=low)
    for name, low in (("crank_rate_max", False), ("crank_rate_min", True)):
        out[name] = _extreme(crk(1), crk(2), crk(3), lowest=low)
    return out


@dataclass(frozen=True)
class FreeFormGait:
    """A free-form gait: sprawl and crank profiles over the stride phase, SI units (rad, s).

    Attributes
    ----------
    tp : float
        Actuation period, one stride, s.
    Om : float
        Sprawl offset, the mean of theta_m over a stride, rad.
    sprawl_cos, sprawl_sin : tuple of float
        a_k, b_k (rad), k = 1..K: theta_m(sigma) = Om + sum_k a_k cos(2 pi k sigma) +
        b_k sin(2 pi k sigma).
    crank_cos, crank_sin : tuple of float
        c_k, d_k (rad): the left crank's rotation relative to the body, 2 pi sigma +
        sum_k c_k cos(2 pi k sigma) + d_k sin(2 pi k sigma).

    Notes
    -----
    The four tuples have the same length K, 1 <= K <= :data:`K_MAX`; the crank must turn
    forward at every phase (rate > 0: it makes exactly one turn per stride and never
    reverses). Raises InputError otherwise.
    """

    tp: float
    Om: float
    sprawl_cos: tuple[float, ...]
    sprawl_sin: tuple[float, ...]
    crank_cos: tuple[float, ...]
    crank_sin: tuple[float, ...]
    kind: ClassVar[str] = "free-form"

    def __post_init__(self) -> None:
        for name, unit in (("tp", "s"), ("Om", "rad")):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)):
                raise InputError(f"{name} must be a number ({unit}), got {v!r}")
            if not math.isfinite(v):
                raise InputError(f"{name} must be a finite number ({unit}), got {v!r}")
            object.__setattr__(self, name, float(v))
        if self.tp <= 0:
            raise InputError(f"tp = {fmt(self.tp)} s must be > 0 s")
        lengths = set()
        for name in _NAMES:
            raw = getattr(self, name)
            try:
                vals = tuple(raw)
            except TypeError:
                raise InputError(f"{name} must be a list of numbers (rad), got {raw!r}") from None
            for i, v in enumerate(vals):
                if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) \
                        or not math.isfinite(v):
                    raise InputError(f"{name}[{i}] (harmonic {i + 1}) must be a finite number "
                                     f"(rad), got {v!r}")
            object.__setattr__(self, name, tuple(float(v) for v in vals))
            lengths.add(len(vals))
        if len(lengths) != 1:
            raise InputError("sprawl_cos, sprawl_sin, crank_cos and crank_sin must have the "
                             "same number of harmonics, got lengths "
                             + ", ".join(str(len(getattr(self, n))) for n in _NAMES))
        k = lengths.pop()
        if not 1 <= k <= K_MAX:
            raise InputError(f"harmonics K = {k} must be in 1..{K_MAX} (the bound of a "
                             "free-form profile)")
        lo, at = self.crank_rate_min()
        if lo <= 0:
            raise InputError(f"the crank must turn forward at every phase (one turn per stride,"
                             f" never reversing): its rate falls to {fmt(lo)} x the mean at "
                             f"sigma = {at:.4f}")

    # ------------------------------------------------------------------ construction
    @classmethod
    def from_sinusoid(cls, gait: Gait, harmonics: int = 1) -> FreeFormGait:
        """The sinusoidal gait as a free-form one: a_1 = Am cos phim, b_1 = -Am sin phim."""
        if not isinstance(gait, Gait):
            raise InputError(f"gait must be a gaitopt.Gait, got {type(gait).__name__}")
        if isinstance(harmonics, bool) or not isinstance(harmonics, int) \
                or not 1 <= harmonics <= K_MAX:
            raise InputError(f"harmonics K = {harmonics!r} must be an integer in 1..{K_MAX}")
        z = [0.0] * harmonics
        a, b = list(z), list(z)
        a[0], b[0] = gait.Am * math.cos(gait.phim), -gait.Am * math.sin(gait.phim)
        return cls(gait.tp, gait.Om, tuple(a), tuple(b), tuple(z), tuple(z))

    @classmethod
    def from_vector(cls, w: np.ndarray) -> FreeFormGait:
        """From (tp s, Om rad, a (K), b (K), c (K), d (K)): the optimiser's variables."""
        w = np.asarray(w, dtype=float).ravel()
        k = (len(w) - 2) // 4
        if len(w) != 2 + 4 * k or k < 1:
            raise InputError(f"a free-form gait vector has 2 + 4K entries, got {len(w)}")
        parts = [tuple(w[2 + i * k:2 + (i + 1) * k]) for i in range(4)]
        return cls(float(w[0]), float(w[1]), *parts)

    def vector(self, harmonics: int | None = None) -> np.ndarray:
        """(tp, Om, a, b, c, d), zero-padded to ``harmonics`` (default K): :meth:`from_vector`."""
        k = self.harmonics if harmonics is None else harmonics
        if k < self.harmonics:
            raise InputError(f"cannot write {self.harmonics} harmonics into {k}")
        return np.concatenate([[self.tp, self.Om], self.shape(k)])

    def shape(self, harmonics: int | None = None) -> np.ndarray:
        """The shape vector h = (a, b, c, d), each zero-padded to ``harmonics``, rad."""
        k = self.harmonics if harmonics is None else harmonics
        out = np.zeros(4 * k)
        for i, name in enumerate(_NAMES):
            v = getattr(self, name)
            out[i * k:i * k + len(v)] = v
        return out

    def with_harmonics(self, harmonics: int) -> FreeFormGait:
        """The same gait written with more harmonics (zero-padded)."""
        return FreeFormGait.from_vector(self.vector(harmonics))

    # ------------------------------------------------------------------ the sinusoid
    def is_sinusoid(self, tol: float = SINUSOID_TOL) -> bool:
        """Only a_1, b_1 (and Om, tp) differ from 0 by more than ``tol`` rad."""
        rest = (*self.sprawl_cos[1:], *self.sprawl_sin[1:], *self.crank_cos, *self.crank_sin)
        return all(abs(v) <= tol for v in rest)

    def to_sinusoid(self, tol: float = SINUSOID_TOL) -> Gait:
        """The sinusoidal gait this one is (Am = ``|a_1 - i b_1|``, phim = ``arg(a_1 - i b_1)``).

        Raises
        ------
        InputError
            When a coefficient other than a_1, b_1 exceeds ``tol`` rad.
        """
        if not self.is_sinusoid(tol):
            raise InputError("the free-form gait is not a sinusoid: harmonics above the first "
                             "or a varying crank rate")
        a, b = self.sprawl_cos[0], self.sprawl_sin[0]
        am = math.hypot(a, b)
        phim = math.atan2(-b, a) % (2 * math.pi) if am > 0 else math.pi
        return Gait(am, self.Om, phim, self.tp)

    # ------------------------------------------------------------------ profiles
    @property
    def harmonics(self) -> int:
        """Number of harmonics K."""
        return len(self.sprawl_cos)

    def sprawl(self, sigma: Any, order: int = 0) -> np.ndarray:
        """theta_m (rad) at phase sigma, or its ``order``-th derivative d^n/dsigma^n."""
        v = series(sigma, np.array(self.sprawl_cos), np.array(self.sprawl_sin), order)
        return v + self.Om if order == 0 else v

    def crank(self, sigma: Any, order: int = 0, side: int = 1) -> np.ndarray:
        """The crank's rotation relative to the body from the left crank's home (rad; rho_L, or
        rho_R = rho_L(sigma - 1/2) + 2 pi for side -1) at phase sigma, or its ``order``-th
        derivative d^n/dsigma^n."""
        s = np.asarray(sigma, dtype=float)
        shift = 0.0 if side == 1 else 0.5
        v = series(s - shift, np.array(self.crank_cos), np.array(self.crank_sin), order)
        if order == 0:
            return v + 2 * math.pi * s + (0.0 if side == 1 else math.pi)
        return v + (2 * math.pi if order == 1 else 0.0)

    def crank_rate_min(self) -> tuple[float, float]:
        """(smallest crank rate as a multiple of its mean 2 pi / tp, the phase where)."""
        def f(s: Any) -> Any:
            return self.crank(s, 1) / (2 * math.pi)

        return _extreme(f, lambda s: self.crank(s, 2) / (2 * math.pi),
                        lambda s: self.crank(s, 3) / (2 * math.pi), lowest=True)

    def crank_rate_max(self) -> tuple[float, float]:
        """(largest crank rate as a multiple of its mean, the phase where)."""
        return _extreme(lambda s: self.crank(s, 1) / (2 * math.pi),
                        lambda s: self.crank(s, 2) / (2 * math.pi),
                        lambda s: self.crank(s, 3) / (2 * math.pi), lowest=False)

    def sprawl_range(self) -> tuple[float, float]:
        """(lowest, highest) sprawl over a stride, rad."""
        lo = _extreme(self.sprawl, lambda s: self.sprawl(s, 1), lambda s: self.sprawl(s, 2),
                      lowest=True)[0]
        hi = _extreme(self.sprawl, lambda s: self.sprawl(s, 1), lambda s: self.sprawl(s, 2),
                      lowest=False)[0]
        return lo, hi

    def sprawl_rate_peak(self) -> float:
        """Largest ``|d theta_m / d sigma|`` over a stride, rad per stride."""
        hi = _extreme(lambda s: self.sprawl(s, 1), lambda s: self.sprawl(s, 2),
                      lambda s: self.sprawl(s, 3), lowest=False)[0]
        lo = _extreme(lambda s: self.sprawl(s, 1), lambda s: self.sprawl(s, 2),
                      lambda s: self.sprawl(s, 3), lowest=True)[0]
        return max(abs(hi), abs(lo))

    def peak_motor_speeds(self, N: float, Ns: float) -> dict[str, float]:
        """Peak motor-shaft speeds, rad/s: arm N rho' / tp, sprawl Ns theta_m' / tp (eq. 15)."""
        return {"arm": N * 2 * math.pi * self.crank_rate_max()[0] / self.tp,
                "sprawl": Ns * self.sprawl_rate_peak() / self.tp}

    # ------------------------------------------------------------------ the Gait interface
    def degrees(self) -> dict[str, Any]:
        """The gait as a plain dict: ``kind``, ``tp`` (s), ``Om`` (deg), ``harmonics`` and the
        coefficients in deg (``sprawl_cos_deg``, ...), plus the sprawl range (deg) and the
        crank rate range (multiples of its mean) they give."""
        lo, hi = self.sprawl_range()
        d: dict[str, Any] = {"kind": self.kind, "tp": self.tp, "Om": math.degrees(self.Om),
                             "harmonics": self.harmonics}
        for name in _NAMES:
            d[f"{name}_deg"] = [math.degrees(v) for v in getattr(self, name)]
        d["sprawl_range_deg"] = [math.degrees(lo), math.degrees(hi)]
        d["crank_rate_range"] = [self.crank_rate_min()[0], self.crank_rate_max()[0]]
        return d

    def label(self) -> str:
        """One line for titles: ``free-form (K harmonics): tp 0.514 s, Om -2.4°, sprawl
        -5..0.63°, crank rate 0.83..1.07 x its mean``."""
        lo, hi = (math.degrees(v) for v in self.sprawl_range())
        return (f"free-form ({self.harmonics} harmonic{'s' if self.harmonics > 1 else ''}): "
                f"tp {self.tp:.4g} s, Om {math.degrees(self.Om):.3g}°, sprawl {lo:.3g}..{hi:.3g}°,"
                f" crank rate {self.crank_rate_min()[0]:.3g}..{self.crank_rate_max()[0]:.3g} x "
                "its mean")

    def check_model_range(self) -> None:
        """Raise InputError when tp is outside the model's range (:data:`TP_MIN`..TP_MAX)."""
        if not TP_MIN <= self.tp <= TP_MAX:
            raise InputError(f"tp = {self.tp:.6g} s is outside the model's range "
                             f"[{TP_MIN:g}, {TP_MAX:g}] s")

    def check_geometry(self, robot: RobotParams) -> None:
        """Raise InputError when the sprawl leaves the open interval of
        :attr:`RobotParams.sprawl_geometry_limits` (the arm geometry of eq. 1 degenerates)."""
        lo, hi = robot.sprawl_geometry_limits
        s_lo, s_hi = self.sprawl_range()
        if not (lo < s_lo and s_hi < hi):
            raise InputError(f"sprawl range {math.degrees(s_lo):.4g}..{math.degrees(s_hi):.4g} "
                             f"deg must lie inside ({math.degrees(lo):.4g}, "
                             f"{math.degrees(hi):.4g}) deg: beyond it the arm geometry (eq. 1) "
                             "is degenerate")

    def check_limits(self, robot: RobotParams) -> None:
        """Raise InputError when the gait leaves the robot file's ``[limits]``: the sprawl
        range (its true extremes, 1e-6 deg tolerance), tp, and the motor speed limits."""
        check_sprawl_and_period(*self.sprawl_range(), self.tp, robot)

    def swing(self) -> tuple[float, float]:
        """(half the sprawl's range, its centre), rad: the free-form Am and Om equivalents."""
        lo, hi = self.sprawl_range()
        return (hi - lo) / 2, (hi + lo) / 2

    def outside_validated(self, robot: RobotParams) -> list[str]:
        """Where the gait leaves the robot file's ``[validated]`` ranges: tp, the sprawl's
        half range (against Am's) and its centre (against Om's)."""
        am, om = self.swing()
        out = []
        for name, v, (lo, hi), unit, k in (("tp", self.tp, robot.validated_tp, "s", 1.0),
                                           ("sprawl half range", am, robot.validated_Am, "deg",
                                            1 / _DEG),
                                           ("sprawl centre", om, robot.validated_Om, "deg",
                                            1 / _DEG)):
            if not lo - 1e-9 <= v <= hi + 1e-9:
                out.append(f"{name} {v * k:.3g} {unit} outside the validated "
                           f"{lo * k:g}..{hi * k:g} {unit}")
        if not self.is_sinusoid(1e-6):
            out.append("free-form profiles (the robot was validated on sinusoidal gaits)")
        return out


AnyGait = Gait | FreeFormGait


def gait_kind(gait: Any) -> str:
    """``"sinusoid"`` or ``"free-form"``."""
    return "free-form" if isinstance(gait, FreeFormGait) else "sinusoid"


def gait_dict(gait: AnyGait) -> dict[str, Any]:
    """A gait of either family as a plain dict with its ``kind`` (JSON ``gait``)."""
    if isinstance(gait, FreeFormGait):
        return gait.degrees()
    return {"kind": "sinusoid", **gait.degrees()}


def gait_from_dict(d: dict[str, Any], where: str = "gait") -> AnyGait:
    """:func:`gait_dict` read back (degrees, seconds).

    Raises
    ------
    InputError
        A dict of neither kind, or bad entries.
    """
    if not isinstance(d, dict):
        raise InputError(f"{where} must be a table of a gait, got {d!r}")
    kind = d.get("kind", "sinusoid")
    if kind == "sinusoid":
        try:
            return Gait.from_degrees(d["Am"], d["Om"], d["phim"], d["tp"])
        except KeyError as exc:
            raise InputError(f"{where}: a sinusoidal gait needs {exc.args[0]}") from None
    if kind != "free-form":
        raise InputError(f"{where}: kind must be 'sinusoid' or 'free-form', got {kind!r}")
    try:
        vals = [d[f"{n}_deg"] for n in _NAMES]
        if not all(isinstance(v, list) for v in vals):
            raise InputError(f"{where}: the coefficients must be lists of numbers (deg)")
        return FreeFormGait(d["tp"], d["Om"] * _DEG,
                            *(tuple(float(x) * _DEG for x in v) for v in vals))
    except KeyError as exc:
        raise InputError(f"{where}: a free-form gait needs {exc.args[0]}") from None
    except TypeError:
        raise InputError(f"{where}: the coefficients must be numbers (deg)") from None


__all__ = ["K_MAX", "AnyGait", "FreeFormGait", "gait_dict", "gait_from_dict", "gait_kind",
           "profile_extremes", "series"]
