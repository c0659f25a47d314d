"""Jacobi: every slave steps from the same communication point with the inputs the others published there."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from ehsm.execution.algorithms.base import Options
from ehsm.execution.algorithms.extrapolation import InputSchemeOption
from ehsm.execution.algorithms.fixed import FixedStep


@dataclass(frozen=True)
class JacobiOptions(Options):
    inputs: Literal["hold", "linear"] = "hold"
    """What a connected Real input holds over a step: 'hold' (the latest output) or 'linear' (the line through the
    source's last two points, at the end or the middle of the step; :mod:`ehsm.execution.algorithms.extrapolation`)."""


class Jacobi(InputSchemeOption, FixedStep):
    """Gather and set every due slave's inputs from the outputs at t, step them all, then publish outputs.
    First order in the communication step with inputs held (the default), second with linear inputs."""

    name = "jacobi"
    Options = JacobiOptions
    libcosim_fixed_step = True

    def phase_stages(self, phase):
        """One stage: the slaves starting a step in this phase, then those ending one publish."""
        return ((self.starts[phase], self.ends[phase]),)
