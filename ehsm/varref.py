"""A reference to one variable of one component (``component.variable``): the key of connections, recording,
bonds and the exchange.

Its own module, importing nothing of the master, so that the algorithms (which name the variables they monitor)
and the scenario package (which asks the algorithm registry while validating, :mod:`ehsm.scenario`) do not import
each other.
"""
from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class VarRef:
    component: str
    variable: str

    def __str__(self) -> str:
        return f"{self.component}.{self.variable}"
