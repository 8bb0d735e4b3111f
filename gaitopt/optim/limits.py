"""The bounds of one solve: the problem's bounds intersected with the robot's limits.

Each bound remembers which limit set it (``Limits.by``), so that an active bound at the
optimum can be reported by name ("tp_min", "arm motor speed", ...). The node count of the
transcription is checked here too, against the stance integrator's RK4 steps per phase,
before any NLP is built.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from gaitopt import model
from gaitopt.core.errors import InputError
from gaitopt.core.problem import Problem
from gaitopt.core.robot import RobotParams
from gaitopt.model.stance import STEPS_PER_PHASE

DEG = math.pi / 180
RPM = 60 / (2 * math.pi)  # rpm per rad/s


def check_nodes(nodes: int) -> None:
    """Raise InputError unless ``nodes`` (per phase) divides the RK4 steps per phase."""
    steps = STEPS_PER_PHASE
    if isinstance(nodes, bool) or not isinstance(nodes, int) or nodes < 1 or steps % nodes:
        divisors = [d for d in range(1, steps + 1) if steps % d == 0]
        raise InputError(f"solver.nodes_per_phase = {nodes!r} must divide {steps} (the RK4 "
                         f"steps per stance phase of the simulation): one of "
                         f"{', '.join(map(str, divisors))}")


@dataclass(frozen=True)
class Limits:
    """Bounds of one solve, SI units (rad, s, rad/s), from the robot file and the problem.

    Attributes
    ----------
    Am, Om, phim, tp : tuple of float
        (lower, upper) bounds of the gait parameters.
    sprawl : tuple of float
        Range of the sprawl angle theta_m = Om -+ Am, rad.
    arm_speed_max, sprawl_speed_max : float
        Motor-shaft speed limits, rad/s.
    hardware : bool
        The hardware limits are enforced: motor voltage and current along the orbit, the
        claws' engagement at each grab (and the claw closing time, in the tp bound).
    grab_hook_max : float
        Largest hook speed of the grabbing hand at a switch (its velocity along its arm,
        away from the body: :mod:`gaitopt.model.claw`), m/s: the claws' catch speed, so that
        every grab of an optimised gait holds at once.
    by : dict of str
        Which limit sets each gait bound: keys ``"<name>_lo"``/``"<name>_hi"`` (e.g.
        ``"tp_lo"``), values the limit's name (e.g. ``"arm motor speed"``, ``"tp_min"``,
        ``"problem bounds"``).
    """

    Am: tuple[float, float]
    Om: tuple[float, float]
    phim: tuple[float, float]
    tp: tuple[float, float]
    sprawl: tuple[float, float]
    arm_speed_max: float
    sprawl_speed_max: float
    hardware: bool = True
    grab_hook_max: float = math.inf
    by: dict[str, str] = field(default_factory=dict, compare=False)

    def gait_bounds(self, name: str) -> tuple[float, float]:
        """(lower, upper) bound of the gait parameter ``name`` (model.GAIT_NAMES)."""
        return getattr(self, name)

    @property
    def phim_free(self) -> bool:
        """phim spans a whole turn: it is periodic, so it gets no bound at all."""
        return self.phim[1] - self.phim[0] >= 2 * math.pi


def _tightest(candidates: dict[str, float], lower: bool) -> tuple[float, str]:
    """The tightest of several named bounds: the largest lower or the smallest upper one
    (the first named on a tie)."""
    pick = max if lower else min
    name = pick(candidates, key=lambda k: candidates[k])
    return candidates[name], name


def limits(problem: Problem, robot: RobotParams) -> Limits:
    """Intersect the problem's bounds with the robot's limits (the problem can only tighten).

    Raises
    ------
    InputError
        When a range is empty after the robot's limits are applied.
    """
    geo_lo, geo_hi = robot.sprawl_geometry_limits
    spr_lo, spr_lo_by = _tightest({"sprawl_min": robot.sprawl_min,
                                   "sprawl geometry": geo_lo + DEG}, lower=True)
    spr_hi, spr_hi_by = _tightest({"sprawl_max": robot.sprawl_max,
                                   "sprawl geometry": geo_hi - DEG}, lower=False)
    # the arm motors turn at N omega (eq. 15): the speed limit is a shortest period, the
    # period at which the peak arm speed equals the limit (the speed scales as 1 / tp)
    arm_at_1s = model.peak_motor_speeds(0.0, 1.0, robot.N, robot.Ns)["arm"]
    # the robot's limits first: on a tie (a problem bound equal to the robot's) they name it
    lo = {"tp": {"tp_min": robot.tp_min,
                 "arm motor speed": arm_at_1s / robot.arm_motor_speed_max},
          "Am": {}, "Om": {spr_lo_by: spr_lo}}
    hi = {"tp": {"tp_max": robot.tp_max}, "Am": {"sprawl range": (spr_hi - spr_lo) / 2},
          "Om": {spr_hi_by: spr_hi}}
    if problem.hardware_limits:  # a step leaves the claws time to close before the overlap
        lo["tp"]["claw close time"] = 2 * (robot.claw_close_time + robot.claw_overlap)
    if problem.within_validated:
        for name, (vlo, vhi) in (("tp", robot.validated_tp), ("Am", robot.validated_Am),
                                 ("Om", robot.validated_Om)):
            lo[name]["validated range"], hi[name]["validated range"] = vlo, vhi
    user = {"tp": problem.tp_s, "Am": (problem.Am_deg[0] * DEG, problem.Am_deg[1] * DEG),
            "Om": (problem.Om_deg[0] * DEG, problem.Om_deg[1] * DEG)}
    bounds, by = {}, {}
    for name in ("tp", "Am", "Om"):
        lo[name]["problem bounds"], hi[name]["problem bounds"] = user[name]
        b_lo, by[f"{name}_lo"] = _tightest(lo[name], lower=True)
        b_hi, by[f"{name}_hi"] = _tightest(hi[name], lower=False)
        bounds[name] = (b_lo, b_hi)
    for name, unit, k in (("tp", "s", 1), ("Am", "deg", 1 / DEG), ("Om", "deg", 1 / DEG)):
        b_lo, b_hi = bounds[name]
        if b_lo > b_hi:
            key = f"{name}_{unit}"
            raise InputError(f"bounds.{key}: empty range [{b_lo * k:.4g}, {b_hi * k:.4g}] {unit} "
                             "after applying the robot's limits")
    by.update({"phim_lo": "problem bounds", "phim_hi": "problem bounds",
               "sprawl_lo": spr_lo_by, "sprawl_hi": spr_hi_by})
    hw = problem.hardware_limits
    return Limits(Am=bounds["Am"], Om=bounds["Om"],
                  phim=(problem.phim_deg[0] * DEG, problem.phim_deg[1] * DEG),
                  tp=bounds["tp"], sprawl=(spr_lo, spr_hi),
                  arm_speed_max=robot.arm_motor_speed_max,
                  sprawl_speed_max=robot.sprawl_motor_speed_max, hardware=hw,
                  grab_hook_max=robot.claw_catch_speed if hw else math.inf, by=by)
