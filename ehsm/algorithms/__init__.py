"""Co-simulation algorithms behind one interface (:class:`~ehsm.algorithms.base.Algorithm`)."""
from __future__ import annotations

from .adaptive import Adaptive
from .base import Algorithm, Exchange, Plan, TimeBase, dependency_order, make_plan
from .gauss_seidel import GaussSeidel
from .iterative import Iterative
from .jacobi import Jacobi
from .variable_step import VariableStep

REGISTRY = {"jacobi": Jacobi, "gauss-seidel": GaussSeidel, "iterative": Iterative, "variable": VariableStep,
            "adaptive": Adaptive}


def tick_length(experiment) -> float:
    """The tick: the communication step, or ``min_step`` for the variable-step scheme."""
    if experiment.algorithm == "variable":
        return float(experiment.options.get("min_step", experiment.step / 1024))
    return experiment.step


def create(experiment) -> Algorithm:
    """The algorithm an experiment names, with its options."""
    if experiment.algorithm == "variable":
        return VariableStep(experiment.options, initial_step=experiment.step)
    opts = {k: v for k, v in experiment.options.items() if k != "order"}
    return REGISTRY[experiment.algorithm](opts)


__all__ = ["Algorithm", "Exchange", "Plan", "TimeBase", "Jacobi", "GaussSeidel", "Iterative", "VariableStep", "Adaptive",
           "REGISTRY", "create", "tick_length", "dependency_order", "make_plan"]
