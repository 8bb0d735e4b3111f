"""gaitopt: gait design for the two-arm dynamic climbing robot of Ko et al. (2016)."""

from importlib.metadata import PackageNotFoundError, version

from .errors import InputError
from .gait import Gait
from .robot import RobotParams, load_robot
from .simulation import SimResult, simulate

try:
    __version__ = version("gaitopt")
except PackageNotFoundError:  # running from a source tree
    __version__ = "0.0.0+unknown"

__all__ = ["Gait", "InputError", "RobotParams", "SimResult", "load_robot", "simulate",
           "__version__"]
