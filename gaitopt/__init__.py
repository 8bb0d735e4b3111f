"""gaitopt: gait design for the two-arm dynamic climbing robot of Ko et al. (2016).

The library is layered; each layer imports only the ones below it (a test checks this)::

    cli         the gaitopt command
    views       reports, plots, the paper's figures, animation
    plan        gait library, planner, steering
    optim | fit gait optimisation | calibration from recordings
    sweep | export   parameter sweeps | setpoint tables for the robot
    sim         the stride core and its drivers: simulate, schedules, the closed loop
    model | controller   CasADi equations, integrators, code generation | the robot side
    core        robot file, gait, problem, results, file I/O, errors

The names below are the public face, each imported on first use (so ``import gaitopt``
is instant, and the command line can catch a Ctrl-C during the heavy imports of CasADi and
the model); sweeps are the subpackage :mod:`gaitopt.sweep` (``gaitopt.sweep.sweep``,
``gaitopt.sweep.sweep_to_csv``).
"""

from __future__ import annotations

# Only what the interpreter has loaded already, or nearly (importlib.abc alone costs 18 ms):
# the shorter this module's import, the smaller the window in which a Ctrl-C is Python's.
import importlib
import importlib.machinery
import sys

TYPE_CHECKING = False  # type checkers take it as true (importing typing costs start-up time)
if TYPE_CHECKING:  # the types of the lazy names below, for type checkers only (same modules)
    from gaitopt.core.errors import InputError as InputError
    from gaitopt.core.freeform import FreeFormGait as FreeFormGait
    from gaitopt.core.gait import Gait as Gait
    from gaitopt.core.gaitfile import load_gait as load_gait
    from gaitopt.core.gaitfile import write_gait as write_gait
    from gaitopt.core.problem import Problem as Problem
    from gaitopt.core.problem import load_problem as load_problem
    from gaitopt.core.robot import RobotParams as RobotParams
    from gaitopt.core.robot import load_robot as load_robot
    from gaitopt.core.version import __version__ as __version__
    from gaitopt.export.setpoint_table import setpoints as setpoints
    from gaitopt.export.setpoint_table import write_setpoints as write_setpoints
    from gaitopt.optim.optimizer import GaitOptimizer as GaitOptimizer
    from gaitopt.optim.optimizer import GaitSolution as GaitSolution
    from gaitopt.optim.optimizer import optimize as optimize
    from gaitopt.optim.pareto import pareto_front as pareto_front
    from gaitopt.optim.profiles import optimize_gait as optimize_gait
    from gaitopt.sim.closedloop import run_closed_loop as run_closed_loop
    from gaitopt.sim.freeform import simulate_gait as simulate_gait
    from gaitopt.sim.results import ClosedLoopResult as ClosedLoopResult
    from gaitopt.sim.results import SimResult as SimResult
    from gaitopt.sim.sinusoid import simulate as simulate

#: Public names, imported on first use: name -> module.
_LAZY = {
    "InputError": "gaitopt.core.errors", "Gait": "gaitopt.core.gait",
    "RobotParams": "gaitopt.core.robot", "load_robot": "gaitopt.core.robot",
    "__version__": "gaitopt.core.version", "SimResult": "gaitopt.sim.results",
    "simulate": "gaitopt.sim.sinusoid",
    "GaitOptimizer": "gaitopt.optim.optimizer", "GaitSolution": "gaitopt.optim.optimizer",
    "optimize": "gaitopt.optim.optimizer", "Problem": "gaitopt.core.problem",
    "load_problem": "gaitopt.core.problem", "setpoints": "gaitopt.export.setpoint_table",
    "write_setpoints": "gaitopt.export.setpoint_table", "run_closed_loop": "gaitopt.sim.closedloop",
    "ClosedLoopResult": "gaitopt.sim.results",
    "FreeFormGait": "gaitopt.core.freeform", "simulate_gait": "gaitopt.sim.freeform",
    "load_gait": "gaitopt.core.gaitfile", "write_gait": "gaitopt.core.gaitfile",
    "optimize_gait": "gaitopt.optim.profiles", "pareto_front": "gaitopt.optim.pareto",
}

#: Module names of earlier layouts (0.1's flat modules, then the robotio and simulation
#: modules) and where they live in 0.2. Importing an old name warns (DeprecationWarning) and
#: gives the module at its new place, so older scripts keep working through 0.2; the names
#: go in 0.3. README "Layout" lists them.
MOVED = {
    "gaitopt.simulation": "gaitopt.sim.sinusoid", "gaitopt.robotio": "gaitopt.export",
    "gaitopt.robotio.export": "gaitopt.export.setpoint_table",
    "gaitopt.robotio.closedloop": "gaitopt.sim.closedloop",
    "gaitopt.robotio.sensors": "gaitopt.sim.sensors",
    "gaitopt.robotio.feasibility": "gaitopt.sim.feasibility",
    "gaitopt.plan.schedule": "gaitopt.sim.schedule",
    "gaitopt.errors": "gaitopt.core.errors", "gaitopt.fileio": "gaitopt.core.fileio",
    "gaitopt.robot": "gaitopt.core.robot", "gaitopt.gait": "gaitopt.core.gait",
    "gaitopt.problem": "gaitopt.core.problem", "gaitopt.progress": "gaitopt.core.progress",
    "gaitopt.stance": "gaitopt.model.stance", "gaitopt.codegen": "gaitopt.model.codegen",
    "gaitopt.shooting": "gaitopt.optim.shooting", "gaitopt.optimize": "gaitopt.optim.optimizer",
    "gaitopt.closedloop": "gaitopt.sim.closedloop",
    "gaitopt.sweep_grid": "gaitopt.sweep.grid", "gaitopt.sweep_eval": "gaitopt.sweep.evaluate",
    "gaitopt.sweep_table": "gaitopt.sweep.table", "gaitopt.sweep_plot": "gaitopt.views.sweep_plot",
    "gaitopt.sweep_cli": "gaitopt.cli.sweep", "gaitopt.plotting": "gaitopt.views.plotting",
    "gaitopt.report": "gaitopt.views.report", "gaitopt.figures": "gaitopt.views.figures",
    "gaitopt.animate": "gaitopt.views.animate", "gaitopt.robot_cli": "gaitopt.cli.robot",
}


if TYPE_CHECKING:  # a Loader for type checkers; at run time importlib.abc is not imported
    from collections.abc import Sequence
    from importlib.abc import Loader as _LoaderBase
    from types import ModuleType
    from typing import Any
else:
    _LoaderBase = object


class _MovedModules(_LoaderBase):
    """Resolve an old module name of :data:`MOVED` to the module at its new place.

    A meta path finder and loader (the protocols of importlib.abc.MetaPathFinder and
    Loader, without importing importlib.abc).
    """

    def find_spec(self, fullname: str, path: Sequence[str] | None,
                  target: ModuleType | None = None) -> importlib.machinery.ModuleSpec | None:
        """A spec loaded by this object for an old name of :data:`MOVED`, else None."""
        if fullname in MOVED:
            return importlib.machinery.ModuleSpec(fullname, self)
        return None

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> ModuleType:
        """The module at the new place, with a DeprecationWarning naming it."""
        import warnings

        warnings.warn(f"{spec.name} moved to {MOVED[spec.name]}; import it from there",
                      DeprecationWarning, stacklevel=2)
        return importlib.import_module(MOVED[spec.name])

    def exec_module(self, module: ModuleType) -> None:
        """Nothing: the module at the new place is already executed."""


if not any(isinstance(f, _MovedModules) for f in sys.meta_path):
    sys.meta_path.append(_MovedModules())


def __getattr__(name: str) -> Any:  # a lazy name's value or a submodule
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    if not name.startswith("_"):
        try:  # a subpackage or module: gaitopt.model, gaitopt.sweep, gaitopt.sim...
            return importlib.import_module(f"gaitopt.{name}")
        except ModuleNotFoundError as exc:
            if exc.name != f"gaitopt.{name}":
                raise
    raise AttributeError(f"module 'gaitopt' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))


__all__ = list(_LAZY)
