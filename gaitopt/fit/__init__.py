"""Calibration of the model to recorded climbs (``gaitopt fit``).

A recorded climb (:func:`read_recording`: CSV ``t,x,y`` in s and m) and the gait it was run
with make a :class:`Run`; :func:`fit` estimates robot-file parameters (the resistance F and
C by default, :data:`FIT_PARAMS` lists all) and each run's time offset and origin by
nonlinear least squares with exact CasADi sensitivities, with standard errors, correlations
and an identifiability verdict (:class:`FitResult`); :func:`write_robot_file` writes the
calibrated robot file.
"""

from .data import Recording, Run, check_run, load_runs, read_recording
from .landscape import cost_grid, unknowns_of
from .parameters import DEFAULT_PARAMS, FIT_PARAMS, FitParam, parse_params
from .propagate import VelocityPrediction, predicted_velocity
from .result import FitResult, RunFit
from .robotfile import robot_toml, write_robot_file
from .solve import METHODS, Calibration, fit
from .synthetic import synthetic_recording, write_recording

__all__ = ["DEFAULT_PARAMS", "FIT_PARAMS", "METHODS", "Calibration", "FitParam", "FitResult",
           "Recording", "Run", "RunFit", "VelocityPrediction", "check_run", "cost_grid", "fit",
           "load_runs", "parse_params", "predicted_velocity", "read_recording", "robot_toml",
           "synthetic_recording", "unknowns_of", "write_recording", "write_robot_file"]
