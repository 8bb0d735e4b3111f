"""Stride-level steering: estimate where the hand grabbed, compare with the plan, re-plan.

The outer loop around the robot's position loop (:func:`gaitopt.sim.closedloop.
run_closed_loop`'s ``on_switch``). Its inputs are the robot's measurements at every hand
switch (:class:`gaitopt.sim.sensors.SwitchReading`: encoder counts, the IMU's body
orientation, the sprawl output sensor), never the model's state:

1. **Estimate.** At a switch both hands hold; the new foothold is the old one plus the
   hand-to-hand vector, from the arm kinematics of the robot file in the body frame
   (shoulders, eq. 14's crank-slider lengths from the counts, the arm directions at the
   measured sprawl) rotated by the IMU's orientation into the wall's frame (dead reckoning
   over switches; the errors add up as a random walk of the sensor noise).
2. **Compare.** After each stride (the left hand grabbed) the measured displacement is
   compared with the plan's (design model's) prediction for that stride; a similarity
   (scale and rotation, a complex number c with exponential forgetting) maps the model's
   displacements to the ones the robot really makes (unmodelled resistance, backlash).
3. **Re-plan.** The stride now starting is committed; from where it will end (the estimate
   plus c times its predicted displacement) the rest is re-planned with the gait library:
   the heading and stride count to the current target in the model's frame (c removed),
   the gait interpolated between the library's entries, the last leg slowed to land on the
   goal. When the change matters, the schedule (the strides played, then the new legs; a
   transition stride into the new gait keeps the motors continuous) gives the table's rows
   from the next stride boundary on, which the controller splices in.

Re-planning is done only at a stride boundary between ordinary strides of a leg, so that a
transition is never cut. Each re-plan is timed (``replan_times_s``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitopt.controller import Sidecar, Table
from gaitopt.core.errors import InputError
from gaitopt.core.gait import Gait
from gaitopt.core.robot import RobotParams
from gaitopt.core.schedule import Leg, Schedule, Stride
from gaitopt.export import schedule_rows
from gaitopt.model import LEFT, RIGHT, body_pose, crank_angle, crank_slider
from gaitopt.model.transition import resolve_schedule, stride_starts
from gaitopt.sim.results import ScheduleResult
from gaitopt.sim.schedule import SAMPLES, simulate_schedule
from gaitopt.sim.sensors import SwitchReading

from .library import GaitLibrary

#: Forgetting factor of the correction estimate (per ordinary stride).
FORGET = 0.7
#: Bounds of the correction: abs(c) in [1/C_SCALE, C_SCALE], arg c within +-C_TURN_DEG (a fit
#: beyond them says more about the fit than about the robot).
C_SCALE, C_TURN_DEG = 4.0, 35.0
#: Slowest speed fraction the steering uses (slower gaits swing little, and backlash eats a
#: small swing: their response to model error is the least like the faster gaits').
STEER_FRACTION_MIN = 0.6
#: The final approach starts this many (fastest) strides from the goal.
FINAL_STRIDES = 4.0
#: The final gait's stride, in tolerances (the stop then misses by about half of it).
FINAL_STRIDE_TOL = 1.4
#: Longest transition of a correction, strides.
MAX_TURN_STRIDES = 2
#: Largest turn of one re-plan, deg (the correction c is a local fit).
MAX_TURN_DEG = 30.0
#: Smallest change of heading (deg) or speed fraction worth a new gait.
MIN_CHANGE_DEG, MIN_CHANGE_FRACTION = 2.5, 0.03


def hand_vector(robot: RobotParams, counts: np.ndarray, theta_b: float,
                theta_m: float) -> np.ndarray:
    """Right hand minus left hand, m, in the wall's frame, from the measurements.

    Arm lengths from the crank angles c = phi / N - (theta_m - home) + c_home (eq. 14 with
    the home calibration; phi from the encoder counts), the crank-slider u(c), the shoulders
    and arm directions in the body frame (section 3), rotated by the body orientation.
    """
    rad = np.asarray(counts, float) * 2 * math.pi / robot.counts_per_rev
    q = {"ln": robot.ln, "l1": robot.l1, "l2": robot.l2}
    u = [float(crank_slider(crank_angle(side, rad[i], theta_m, robot.home_sprawl, robot.N), q))
         for i, side in enumerate((LEFT, RIGHT))]
    hands = body_pose(robot, np.zeros(2), theta_b, u[0], u[1], theta_m)["hands"]
    return hands[1] - hands[0]


@dataclass
class SteeringLog:
    """What the steering saw and did (m, s)."""

    estimates: list[np.ndarray] = field(default_factory=list)
    stride_estimates: list[np.ndarray] = field(default_factory=list)
    corrections: list[complex] = field(default_factory=list)
    replan_times_s: list[float] = field(default_factory=list)
    splices: list[float] = field(default_factory=list)
    repeats: list[int] = field(default_factory=list)


class Steering:
    """The stride-level outer loop (see the module docstring); call it with each reading.

    Parameters
    ----------
    schedule : Schedule
        The plan's schedule (as in the table's sidecar).
    leg_targets : list of int
        Which target each of its legs aims at (0-based; the goal is the last).
    goal : (x, y), m
    waypoints : sequence of (x, y), m
    tol : float
        Tolerance, m.
    library : GaitLibrary
        The gait library of the design robot.
    robot : RobotParams
        The robot file the controller and the plan believe (the design).
    sidecar : Sidecar
        The running table's sidecar (rate, claw overlap, ramp).
    max_strides : int, optional
        Most strides the steered climb may take (default: twice the plan's plus 10).
    """

    def __init__(self, schedule: Schedule, leg_targets: list[int], goal: Any,
                 waypoints: Any, tol: float, library: GaitLibrary, robot: RobotParams,
                 sidecar: Sidecar, max_strides: int | None = None) -> None:
        self.robot, self.lib, self.tol = robot, library, float(tol)
        self.targets = [np.asarray(w, float) for w in waypoints] + [np.asarray(goal, float)]
        self.sidecar = sidecar
        self.rate = sidecar.rate_hz
        self.overlap = sidecar.claw_overlap_s
        self.t0 = sidecar.gait_start_s
        self.schedule = resolve_schedule(schedule, robot)
        self.leg_targets = list(leg_targets)
        pred = simulate_schedule(self.schedule, robot)
        self.strides: list[Stride] = pred.stride_list
        self.pred = pred.footholds[0::2].copy()  # predicted stride-end left footholds
        self.states = self._stride_states(pred)
        self.max_strides = max_strides or 3 * len(self.strides) + 20
        self.hand = np.zeros(2)  # estimated attached-hand position
        self.stride_pos = [np.zeros(2)]  # estimated left foothold after each stride
        self.num = 0j
        self.den = 0.0
        self.target = self.leg_targets[0] if self.leg_targets else len(self.targets) - 1
        self._goal_leg: tuple[float, float, int] | None = None
        self._h_now = 90.0
        self._final: tuple[Gait, np.ndarray] | None = None
        self._final_fitted = False
        self._skip_fit: int | None = None  # a stride whose displacement a failed grab took
        self.log = SteeringLog()

    @staticmethod
    def _stride_states(res: ScheduleResult) -> np.ndarray:
        """Left-stance state at the start of every stride and at the end, (strides + 1, 2)."""
        per = 2 * (SAMPLES + 1)
        idx = np.arange(res.strides) * per
        return np.vstack([np.vstack([res.theta[idx], res.theta_dot[idx]]).T,
                          res.final_state[None, :]])

    @property
    def correction(self) -> complex:
        """Current map from the model's stride displacements to the robot's (complex c:
        robot = c model, a scale and a rotation), bounded by C_SCALE and C_TURN_DEG."""
        if self.den <= 0:
            return 1.0 + 0j
        c = self.num / self.den
        r = float(np.clip(abs(c), 1 / C_SCALE, C_SCALE))
        a = float(np.clip(np.angle(c), -math.radians(C_TURN_DEG), math.radians(C_TURN_DEG)))
        return complex(r * math.cos(a), r * math.sin(a))

    def __call__(self, reading: SwitchReading) -> Table | None:
        """One switch: update the estimate; at a stride's end, maybe a new table segment."""
        d = hand_vector(self.robot, reading.counts, reading.theta_b, reading.theta_m)
        self.hand = self.hand + (d if reading.grabbed == RIGHT else -d)  # right - left
        self.log.estimates.append(self.hand.copy())
        if reading.grabbed != LEFT:
            return None
        t_start = time.perf_counter()
        k = reading.index // 2  # strides done
        self.stride_pos.append(self.hand.copy())
        self.log.stride_estimates.append(self.hand.copy())
        if k < len(self.pred) and self._skip_fit != k:
            done = self.strides[k - 1]
            if (self._final is not None and not self._final_fitted
                    and not done.is_transition and done.start == self._final[0]):
                self.num, self.den, self._final_fitted = 0j, 0.0, True  # fit on it alone
            zp = complex(*(self.pred[k] - self.pred[k - 1]))
            zm = complex(*(self.stride_pos[k] - self.stride_pos[k - 1]))
            self.num = FORGET * self.num + zp.conjugate() * zm
            self.den = FORGET * self.den + abs(zp) ** 2
        self.log.corrections.append(self.correction)
        segment = self._replan(k)
        self.log.replan_times_s.append(time.perf_counter() - t_start)
        return segment

    def repeat(self, k: int, ev: Any, new: Schedule, sidecar: Sidecar) -> None:
        """A grab of stride k (0-based) failed and the stride is played again
        (:mod:`gaitopt.plan.recovery`): the plan gets the stride twice (``new``), the
        predictions a stride that goes nowhere, and the measured footholds an entry for the
        stride end that did not happen.

        A right hand that failed at mid-stride (an odd table switch) leaves the left hand
        where the stride started, which is then that stride's end exactly; a left hand that
        failed at the stride's end leaves no left foothold there, so the entry is the
        predicted one (its stride, with zero predicted displacement, adds nothing to the
        fitted correction).
        """
        mid = ev.switch % 2 == 1
        dup = self.pred[k] if mid else self.pred[min(k + 1, len(self.pred) - 1)]
        self.pred = np.vstack([self.pred[:k + 1], dup[None, :], self.pred[k + 1:]])
        i = min(k + 1, len(self.states) - 1)
        self.states = np.vstack([self.states[:k + 1], self.states[i:i + 1], self.states[k + 1:]])
        self.schedule, self.strides, self.sidecar = new, new.strides(), sidecar
        self.max_strides += 1
        if mid:
            self.stride_pos.append(self.stride_pos[-1].copy())
        else:
            step = self.pred[k + 1] - self.pred[k]
            self.stride_pos.append(self.stride_pos[-1] + _vec(self.correction * complex(*step)))
        self.log.repeats.append(k)

    def skip(self, k: int, ev: Any) -> None:
        """A grab of stride k failed in a transition (:mod:`gaitopt.plan.recovery`): the
        table goes on, so the strides after it climb one stride short of the plan. The
        measured footholds get an entry for the stride end that did not happen (exact for a
        right hand that failed at mid-stride: the left one held; predicted for a left hand
        that failed at the stride's end, whose next stride then makes no headway, so the
        correction it fits skips that stride)."""
        if ev.switch % 2 == 1:
            self.stride_pos.append(self.stride_pos[-1].copy())
        else:
            step = self.pred[min(k + 1, len(self.pred) - 1)] - self.pred[k]
            self.stride_pos.append(self.stride_pos[-1] + _vec(self.correction * complex(*step)))
            self._skip_fit = k + 2
        self.log.repeats.append(k)

    def summary(self) -> dict[str, Any]:
        """What the steering did: re-plans and their times (ms), the last estimate (m), the
        correction (scale, rotation deg)."""
        c = self.correction
        times = np.array(self.log.replan_times_s) * 1e3
        return {"replans": len(self.log.splices), "strides_planned": len(self.strides),
                "strides_repeated": len(self.log.repeats),
                "replan_ms_median": float(np.median(times)) if len(times) else None,
                "replan_ms_max": float(np.max(times)) if len(times) else None,
                "estimated_final_foothold_m": self.stride_pos[-1].tolist(),
                "correction": {"scale": abs(c), "rotation_deg": math.degrees(np.angle(c))},
                "sensors": "IMU body orientation + arm encoders + sprawl output sensor"}

    # ------------------------------------------------------------------ re-plan
    def _replan(self, k: int) -> Table | None:
        """Re-plan after the stride now starting (0-based index k, committed); None keeps
        the plan. Its rows change from the start of stride k + 1 on."""
        if k >= len(self.strides) or k + 1 >= self.max_strides:
            return None
        st = self.strides[k]
        if st.is_transition and st.part < st.parts - 1:
            return None  # never cut a transition: wait for its last stride
        c = self.correction
        step = self.pred[k + 1] - self.pred[k]
        nxt = self.stride_pos[k] + _vec(c * complex(*step))
        cur = self.strides[k].end  # the gait of the committed stride (ordinary)
        if not isinstance(cur, Gait):  # a plan's schedule is of its library's sinusoids
            raise TypeError("steering takes a schedule of sinusoidal gaits")
        self._advance(np.array(self.stride_pos + [nxt]))
        # the current plan as the robot will climb it: the model's rest mapped by c
        rest = self.pred[k + 1:] - self.pred[k + 1]
        path = nxt + np.array([_vec(c * complex(*r)) for r in rest])
        if self._on_track(path):
            return None
        self._h_now = math.degrees(math.atan2(step[1], step[0]))
        self._goal_leg = None
        if self.target == len(self.targets) - 1 and (
                self._final is not None or self._near_goal(nxt, c)):
            legs = self._final_approach(nxt, c, cur)
        else:
            legs = self._legs_to_targets(nxt, c, cur, k)
        prefix = self._prefix(k + 1)
        try:
            legs, cont = self._refine(legs, nxt, c, cur, k)
            new = resolve_schedule(Schedule(tuple(prefix) + tuple(legs)), self.robot)
        except InputError:  # a transition the motors cannot make: keep the plan
            return None
        if new == self.schedule:
            return None
        return self._adopt(new, k, len(prefix), cont)

    def _near_goal(self, nxt: np.ndarray, c: complex) -> bool:
        """True when the goal is within FINAL_STRIDES fastest strides of the robot."""
        v = self.targets[-1] - nxt
        vm = complex(*v) / c
        got = self.lib.interpolate(math.degrees(math.atan2(vm.imag, vm.real)), 1.0)
        if got is None:
            return False
        return bool(np.hypot(*v) <= FINAL_STRIDES * abs(c) * float(np.hypot(*got[1])))

    def _final_approach(self, nxt: np.ndarray, c: complex, cur: Gait) -> list[Leg]:
        """The last strides: one short gait, held, and the stride count that stops nearest.

        On entering, the heading to the goal (in the model's frame) and a speed fraction
        that makes the robot's stride about FINAL_STRIDE_TOL times the tolerance (so that
        stopping on the nearest stride end misses by at most about half of it) give the final
        gait; from then on it is kept (c is then fitted on it alone) unless :meth:`_repick`
        says otherwise, and each re-plan only picks the number of strides whose predicted end
        is nearest to the goal.
        """
        goal = self.targets[-1]
        v = goal - nxt
        if self._final is None or self._repick(v, _vec(c * complex(*self._final[1]))):
            vm = complex(*v) / c
            h = math.degrees(math.atan2(vm.imag, vm.real))
            fast = self.lib.interpolate(h, 1.0)
            if fast is None:
                return []
            L = float(np.hypot(*fast[1]))
            f = float(np.clip(FINAL_STRIDE_TOL * self.tol / max(abs(c) * L, 1e-6),
                              min(self.lib.fractions), 1.0))
            got = self.lib.interpolate(h, f)
            if got is None:
                return []
            self._final = (self._one_stride_turn(cur, self._keep(cur, got[0])), got[1])
            self._final_fitted = False
        gait, stride_m = self._final
        step = _vec(c * complex(*stride_m))  # the robot's stride on the final gait
        along = float(np.dot(v, step) / max(float(np.dot(step, step)), 1e-12))
        n = max(0, int(round(along)))
        if n == 0 or np.hypot(*v) <= self.tol / 2:
            return []
        return [Leg(gait, n)]

    def _repick(self, v: np.ndarray, step: np.ndarray) -> bool:
        """Whether the final gait must change: the goal (``v`` = goal minus the predicted
        position, m) is more than the tolerance away and off the line of the robot's stride
        ``step`` (m): more than tol / 2 aside while ahead, or more than tol behind.

        Within the tolerance the gait is kept: the first stride of a new gait is predicted
        with a correction fitted on another one, and near the goal such a stride was seen to
        overshoot by more than it could gain.
        """
        if np.hypot(*v) <= self.tol:
            return False
        u = step / max(float(np.hypot(*step)), 1e-12)
        along, aside = float(np.dot(u, v)), float(u[0] * v[1] - u[1] * v[0])
        return (abs(aside) > self.tol / 2 and along > 0) or along < -self.tol

    def _advance(self, path: np.ndarray) -> None:
        """On to the next target once the path (estimated, then the committed stride's
        predicted end) has passed the current waypoint: within the tolerance, or beyond it
        along the way from the previous target (a missed waypoint is not climbed back to)."""
        from .planner import polyline_distance

        while self.target < len(self.targets) - 1:
            w = self.targets[self.target]
            prev = self.targets[self.target - 1] if self.target > 0 else np.zeros(2)
            way = w - prev
            beyond = float(np.dot(path[-1] - w, way)) > 0
            if polyline_distance(path, w)[0] > self.tol and not beyond:
                break
            self.target += 1

    def _on_track(self, path: np.ndarray) -> bool:
        """True when the current plan, as the robot will climb it, still meets its targets
        (waypoints within tol / 2, the goal within tol / 3): then it is kept."""
        from .planner import polyline_distance

        for i in range(self.target, len(self.targets) - 1):
            if polyline_distance(path, self.targets[i])[0] > self.tol / 2:
                return False
        return bool(np.hypot(*(path[-1] - self.targets[-1])) <= self.tol / 3)

    def _continue(self, legs: list[Leg], k: int, cur: Gait) -> ScheduleResult | None:
        """The model's prediction of ``legs`` after the committed stride k (from its
        predicted end state and position)."""
        if not legs:
            return None
        i = min(k + 1, len(self.states) - 1)
        return simulate_schedule(Schedule(tuple(legs)), self.robot, x0=self.states[i],
                                 hand0=self.pred[min(k + 1, len(self.pred) - 1)], after=cur)

    def _refine(self, legs: list[Leg], nxt: np.ndarray, c: complex, cur: Gait,
                k: int) -> tuple[list[Leg], ScheduleResult | None]:
        """On the final approach, land the goal leg by simulation: the model's displacement
        of the rest, mapped by c, should end on the goal (a Newton step or two on the goal
        leg's heading and speed fraction, with the library's gaits). Returns the legs and
        the model's prediction of them."""
        cont = self._continue(legs, k, cur)
        info = self._goal_leg
        if info is None or len(legs) != 1 or cont is None:
            return legs, cont
        h, f, n = info
        f_min = max(STEER_FRACTION_MIN, min(self.lib.fractions))
        for _ in range(2):
            d = cont.final_foothold - cont.footholds[0]
            e_m = complex(*(nxt + _vec(c * complex(*d)) - self.targets[-1])) / c
            if abs(e_m) * abs(c) < self.tol / 5:
                break
            got = self.lib.interpolate(h, 1.0)
            if got is None:
                break
            L = float(np.hypot(*got[1]))
            a = math.radians(h)
            J = n * L * np.array([[-f * math.sin(a), math.cos(a)], [f * math.cos(a), math.sin(a)]])
            try:
                dh, df = -np.linalg.solve(J, np.array([e_m.real, e_m.imag]))
            except np.linalg.LinAlgError:
                break
            h = h + float(np.clip(math.degrees(dh), -10, 10))
            f = float(np.clip(f + df, f_min, 1.0))
            got = self.lib.interpolate(h, f)
            if got is None:
                break
            trial = [Leg(self._one_stride_turn(cur, got[0]), n)]
            cand = self._continue(trial, k, cur)
            if cand is None or not cand.success:
                break
            legs, cont = trial, cand
        return legs, cont

    def _legs_to_targets(self, start: np.ndarray, c: complex, cur: Gait, k: int) -> list[Leg]:
        """Legs from ``start`` (m) to the remaining targets, in the model's frame."""
        legs: list[Leg] = []
        pos = start
        gait_now = cur
        for i in range(self.target, len(self.targets)):
            tgt = self.targets[i]
            v = tgt - pos
            goal = i == len(self.targets) - 1
            vm = _vec(complex(*v) / c)  # what the model must do
            dist = float(np.hypot(*vm))
            h = math.degrees(math.atan2(vm[1], vm[0]))
            if not legs:  # turn by at most MAX_TURN_DEG from the committed stride's heading
                dh = (h - self._h_now + 180) % 360 - 180
                h = self._h_now + float(np.clip(dh, -MAX_TURN_DEG, MAX_TURN_DEG))
            if not goal:
                got = self.lib.interpolate(h)
                if got is None:
                    return legs
                L = float(np.hypot(*got[1]))
                n = int(round(dist / max(L, 1e-3)))
                if n == 0 or dist < self.tol:  # here: on to the next target
                    if i == self.target:
                        self.target = i + 1
                    continue
                g = self._keep(gait_now, got[0])
                if not legs:
                    g = self._one_stride_turn(gait_now, g)
                legs.append(Leg(g, n))
                pos = pos + _vec(c * complex(*got[1])) * n
                gait_now = g
                continue
            if np.hypot(*v) <= self.tol / 2:
                break  # the committed stride ends on the goal: stop there
            fast = self.lib.interpolate(h, 1.0)
            if fast is None:
                break
            L = float(np.hypot(*fast[1]))
            n = max(1, math.ceil(dist / max(L, 1e-3) - 1e-9))
            f = dist / (n * L)
            f_min = max(STEER_FRACTION_MIN, min(self.lib.fractions))
            if f < f_min:  # between whole strides: the nearer of n at f_min, n - 1 at full
                over = n * f_min * L - dist  # n strides at f_min overshoot by this
                under = dist - (n - 1) * L  # n - 1 at full speed stop this short
                if n == 1 and dist <= over:
                    break  # stopping here is nearer than one more stride
                if n > 1 and under < over:
                    n, f = n - 1, 1.0
                else:
                    f = f_min
            got = self.lib.interpolate(h, f)
            if got is None:
                break
            g = self._keep(gait_now, got[0])
            if not legs:
                g = self._one_stride_turn(gait_now, g)
            legs.append(Leg(g, n))
            self._goal_leg = (h, f, n)
        return legs

    @staticmethod
    def _keep(current: Gait, new: Gait) -> Gait:
        """The current gait when the new one is not worth a transition."""
        dh = max(abs(current.Am - new.Am), abs(current.Om - new.Om)) * 180 / math.pi
        dphi = abs((current.phim - new.phim + math.pi) % (2 * math.pi) - math.pi)
        small = (dh < MIN_CHANGE_DEG and abs(current.tp - new.tp) < 0.005
                 and (dphi * 180 / math.pi < 3 * MIN_CHANGE_DEG or current.Am < 0.02))
        return current if small else new

    def _prefix(self, strides: int) -> list[Leg]:
        """The legs of the current schedule cut after ``strides`` strides (an ordinary one,
        or a transition's last: its leg then has no stride of its own yet)."""
        out: list[Leg] = []
        played = self.strides[:strides]
        for i, leg in enumerate(self.schedule.legs):
            mine = [s for s in played if s.leg == i]
            if not mine:
                break
            ordinary = sum(1 for s in mine if not s.is_transition)
            out.append(Leg(leg.gait, ordinary, leg.transition_strides))
            if ordinary < leg.strides:
                break
        return out

    def _one_stride_turn(self, current: Gait, new: Gait) -> Gait:
        """``new``, or the gait part of the way to it that a short transition (at most
        MAX_TURN_STRIDES strides) can reach within the motor limits (in (Am cos phim,
        Am sin phim, Om, tp), as the library)."""
        from gaitopt.model.transition import transition_length

        if new == current:
            return new
        for lam in (1.0, 0.6, 0.35, 0.2):
            g = _between(current, new, lam)
            m = transition_length(current, g, self.robot)
            if m is not None and m <= MAX_TURN_STRIDES:
                return g
        return current

    def _adopt(self, new: Schedule, k: int, n_prefix: int,
               cont: ScheduleResult | None) -> Table | None:
        """Make ``new`` the plan: predictions (``cont``: the model's prediction of its legs
        after the prefix), and the table rows from stride k + 1 on."""
        strides = new.strides()
        splice = k + 1
        old_pred, old_states = self.pred, self.states
        if cont is not None and len(new.legs) > n_prefix and splice < len(strides):
            pred = np.vstack([old_pred[:splice + 1], cont.footholds[2::2]])
            states = np.vstack([old_states[:splice], self._stride_states(cont)])
        else:
            pred, states = old_pred[:splice + 1], old_states[:splice]
        starts = stride_starts(strides)
        first = int(round((self.t0 + starts[splice]) * self.rate))
        rows = schedule_rows(new, self.robot, self.rate, self.overlap, first=first)
        if len(rows["t"]) == 0:
            return None
        self.schedule, self.strides, self.pred, self.states = new, strides, pred, states
        self.sidecar = self.sidecar.replace(schedule=new.to_dicts(), rows=int(rows["rows"]),
                                            strides=new.total_strides,
                                            stride_start_s=(self.t0 + starts).tolist())
        self.log.splices.append(float(rows["t"][0]))
        return Table.of_rows(rows["t"], rows["phi"], rows["enc"], rows["claw"], self.rate,
                             self.sidecar)


def _between(a: Gait, b: Gait, lam: float) -> Gait:
    """The gait a fraction lam of the way from a to b, in (Am cos phim, Am sin phim, Om, tp)."""
    za, zb = a.Am * np.exp(1j * a.phim), b.Am * np.exp(1j * b.phim)
    z = za + lam * (zb - za)
    return Gait(float(abs(z)), a.Om + lam * (b.Om - a.Om),
                float(np.angle(z)) % (2 * math.pi) if abs(z) > 1e-12 else math.pi,
                a.tp + lam * (b.tp - a.tp))


def _vec(z: complex) -> np.ndarray:
    return np.array([z.real, z.imag])



def plan_table(plan: Any, robot: RobotParams, library: GaitLibrary, rate: float | None = None,
               claw_overlap: float | None = None) -> Any:
    """The setpoint table of a plan, its sidecar carrying what the steering needs.

    The table is the plan's schedule through
    :func:`gaitopt.export.setpoint_table.schedule_setpoints` (one table, transitions
    included); the sidecar's ``plan`` holds the goal, waypoints, tolerance, each leg's target
    and the gait library's settings.

    Returns
    -------
    gaitopt.export.setpoint_table.SetpointTable
    """
    from gaitopt.export import schedule_setpoints

    table = schedule_setpoints(plan.schedule, robot, rate=rate, claw_overlap=claw_overlap)
    table.sidecar = table.sidecar.replace(plan={
        "goal_m": plan.goal.tolist(), "waypoints_m": plan.waypoints.tolist(),
        "tol_m": plan.tol, "leg_targets": list(plan.leg_targets),
        "predicted_final_foothold_m": plan.final_foothold.tolist(), "time_s": plan.time_s,
        "library": {"headings_deg": list(library.headings), "fractions": list(library.fractions),
                    "margin": library.margin, "key": library.key}})
    return table


def steering_for(sidecar: Sidecar, robot: RobotParams,
                 library: GaitLibrary | None = None) -> Steering:
    """The :class:`Steering` of a plan's table from its sidecar (``plan``, ``schedule``).

    Raises
    ------
    InputError
        When the sidecar has no plan (a table not made by ``gaitopt plan --export``) or its
        plan is malformed.
    """
    from gaitopt.core.errors import InputError as _Err

    info = sidecar.plan
    if not isinstance(info, dict):
        raise _Err("--steer needs a plan's table: its sidecar has no 'plan' (export one with "
                   "gaitopt plan --to X Y --export FILE.csv)")
    try:
        schedule = sidecar.schedule_obj()
        lib_info = info["library"]
        if library is None:
            library = GaitLibrary(robot, headings_deg=tuple(lib_info["headings_deg"]),
                                  fractions=tuple(lib_info["fractions"]),
                                  margin=float(lib_info["margin"]))
        return Steering(schedule, [int(i) for i in info["leg_targets"]], info["goal_m"],
                        info["waypoints_m"], float(info["tol_m"]), library, robot, sidecar)
    except (KeyError, TypeError, ValueError) as exc:
        raise _Err(f"sidecar plan is malformed ({exc!s})") from None
