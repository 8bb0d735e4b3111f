"""One result vocabulary for every computation: a named status, a message, ``success``.

Simulations, optimisations, closed-loop runs, sweeps, fits and plans all return a small
object in the spirit of scipy's ``OdeResult``: the data plus ``status`` (a :class:`Status`),
a human-readable ``message`` and ``success``; a failed integration or solve is a status with
a reason, not an exception. ``to_dict`` gives the plain dict that the CLI prints as JSON.
"""

from __future__ import annotations

import enum
from typing import Any


class Status(enum.StrEnum):
    """Outcome of a computation. String-valued: ``Status.SUCCESS == "success"``,
    ``str(Status.SUCCESS) == "success"``."""

    #: Done as asked.
    SUCCESS = "success"
    #: The computation broke down (an integration diverged, a solver gave up); the message
    #: says where and why.
    FAILED = "failed"
    #: The target cannot be met within the bounds; the result describes the closest one.
    INFEASIBLE = "infeasible"


class Result:
    """Base of the result objects: ``status`` and ``message`` attributes, ``success``.

    Subclasses are dataclasses with the fields ``status`` (:class:`Status`) and ``message``
    (str) and extend :meth:`to_dict` with their data.
    """

    status: Status
    message: str

    @property
    def success(self) -> bool:
        """True when the status is :attr:`Status.SUCCESS`."""
        return self.status == Status.SUCCESS

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-ready dict; the base holds ``status`` (as its string) and ``message``."""
        return {"status": Status(self.status).value, "message": self.message}
