"""The outcome of a calibration: fitted values, their uncertainty, and each run's fit."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitopt.core.results import Result, Status
from gaitopt.core.robot import RobotParams

#: A parameter whose standard error exceeds this fraction of its value is not identifiable.
MAX_RELATIVE_STDERR = 0.25


@dataclass
class RunFit:
    """One run's part of a fit.

    Attributes
    ----------
    file : str
        The recording.
    sha256 : str
        SHA-256 of the recording file.
    time_offset_s : float
        Recording time at which the gait's t = 0 falls, s.
    origin_m : tuple of float
        Recording coordinates of the first left-hand foothold (the model's origin), m.
    rotation_deg : float
        Camera rotation against the wall, deg (0 unless fitted).
    rms_residual_m : float
        RMS of this run's fitted residual components, m.
    samples : int
        Samples in the recording.
    samples_used : int
        Samples the fit used: fewer than ``samples`` when a dense recording was averaged
        down to what the model resolves (:func:`gaitopt.fit.data.decimate`); t, measured,
        fitted are those.
    t : ndarray, shape (n,)
        Sample times, s.
    measured, fitted : ndarray, shape (n, 2)
        Recorded and predicted COM positions at the samples, recording frame, m.
    path_t : ndarray, shape (q,)
        Times of a dense fitted COM path, s (the recording's clock).
    path : ndarray, shape (q, 2)
        The dense fitted COM path, recording frame, m.
    footholds : ndarray, shape (steps + 1, 2)
        Footholds of the fitted model, recording frame, m.
    stderr : dict
        Standard errors of time_offset_s (s), origin_m (m) and rotation_deg (deg) where
        estimated.
    """

    file: str
    sha256: str
    time_offset_s: float
    origin_m: tuple[float, float]
    rotation_deg: float
    rms_residual_m: float
    samples: int
    t: np.ndarray = field(repr=False)
    measured: np.ndarray = field(repr=False)
    fitted: np.ndarray = field(repr=False)
    path_t: np.ndarray = field(repr=False)
    path: np.ndarray = field(repr=False)
    footholds: np.ndarray = field(repr=False)
    stderr: dict[str, Any] = field(default_factory=dict)
    samples_used: int = 0

    @property
    def residual(self) -> np.ndarray:
        """Fitted minus measured COM at the samples, m, shape (n, 2)."""
        return self.fitted - self.measured


@dataclass
class FitResult(Result):
    """Outcome of :func:`gaitopt.fit.fit`, in the spirit of scipy's ``OptimizeResult``.

    Attributes
    ----------
    status : Status
        ``Status.SUCCESS`` (the least-squares solver converged) or ``Status.FAILED`` (its
        reason in ``message``).
    message : str
        Human-readable outcome, including the identifiability warning.
    params : dict
        Fitted value of each parameter, by robot-file key, in the file's unit.
    stderr : dict
        Standard error of each (same unit); inf where the runs do not determine it.
    correlation : ndarray, shape (k, k)
        Correlation matrix of the parameters, in the order of ``params``.
    rms_residual_m : float
        RMS of all fitted residual components (x and y, or x only with ``method="lateral"``), m.
    identifiable : bool
        Every parameter's relative standard error is at most 25 %.
    warnings : list of str
        Warnings (identifiability, parameters on a bound).
    runs : list of RunFit
        Each run's offsets and residuals.
    method : str
        ``"xy"`` or ``"lateral"``.
    robot : RobotParams or None
        The calibrated robot (the starting robot with the fitted values), on success.
    start_robot : RobotParams
        The robot whose values started the fit.
    units : dict
        Unit of each parameter.
    solve_time_s : float
        Wall time of the fit, s.
    iterations : int
        Levenberg-Marquardt iterations of the best start.
    starts : int
        Full fits started.
    notes : list of str
        What was done to the data (a dense recording averaged down), one line each.
    """

    status: Status
    message: str
    params: dict[str, float]
    stderr: dict[str, float]
    correlation: np.ndarray
    rms_residual_m: float
    identifiable: bool
    warnings: list[str]
    runs: list[RunFit]
    method: str
    robot: RobotParams | None
    start_robot: RobotParams
    units: dict[str, str]
    solve_time_s: float = 0.0
    iterations: int = 0
    starts: int = 0
    notes: list[str] = field(default_factory=list)

    def correlation_pairs(self) -> list[tuple[str, str, float]]:
        """Every pair of fitted parameters with their correlation, in the order of ``params``."""
        names = list(self.params)
        return [(a, names[j], float(self.correlation[i, j]))
                for i, a in enumerate(names) for j in range(i + 1, len(names))]

    @property
    def relative_stderr(self) -> dict[str, float]:
        """Standard error over abs(value) of each parameter (inf for a zero value)."""
        return {k: (self.stderr[k] / abs(v) if v != 0 else math.inf)
                for k, v in self.params.items()}

    def to_dict(self) -> dict[str, Any]:
        """The CLI's ``--json`` object: status, message, params, stderr, correlation,
        rms_residual_m, identifiable, runs, solve_time_s (units: the robot file's, m, s).

        Non-finite numbers are returned as floats; :func:`gaitopt.views.report.dumps`
        writes them as null. ``runs[i]`` has file, time_offset_s, origin_m, rms_residual_m,
        samples, rotation_deg when the camera rotation was fitted, and samples_used when a
        dense recording was averaged down.
        """
        runs = []
        for r in self.runs:
            d = {"file": r.file, "time_offset_s": r.time_offset_s, "origin_m": list(r.origin_m),
                 "rms_residual_m": r.rms_residual_m, "samples": r.samples}
            if "rotation_deg" in r.stderr:
                d["rotation_deg"] = r.rotation_deg
            if r.samples_used and r.samples_used != r.samples:
                d["samples_used"] = r.samples_used
            runs.append(d)
        return {**super().to_dict(), "params": dict(self.params),
                "stderr": dict(self.stderr), "correlation": np.asarray(self.correlation).tolist(),
                "rms_residual_m": self.rms_residual_m, "identifiable": self.identifiable,
                "runs": runs, "solve_time_s": self.solve_time_s}
