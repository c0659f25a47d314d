"""A reference to one variable of one component (``component.variable``): the key of connections, recording,
bonds and the exchange.

Its own module, importing nothing of the master, so that the algorithms (which name the variables they monitor) and the
system (which asks the algorithm registry while validating) do not import each other; :mod:`ehsm.scenario.system`
re-exports it.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class VarRef:
    component: str
    variable: str

    def __str__(self) -> str:
        return f"{self.component}.{self.variable}"
