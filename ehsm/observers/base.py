"""The observer interface (see :mod:`ehsm.observers`): its own module so that the observers import it without
importing the package that imports them."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable


@dataclass(frozen=True)
class CompiledStep:
    """An observer's per-step work as a compiled run of steps (:mod:`ehsm.execution.step_runs`) does it, instead of
    calling ``step_complete`` after every step: the same operations, so the results are the same bit for bit."""

    kernel: Callable
    """The compiled function the run calls after every step, ``kernel(outputs, t, *arrays)``: one of the kernels
    the run knows (:data:`ehsm.execution.step_runs.KERNELS`)."""
    prepare: Callable[[int], tuple]
    """Called before a run of up to k steps (the observer started): the arrays the kernel reads and updates in
    place."""
    done: Callable[[], None]
    """Called after the run, also when it ended on a failure: the observer takes up what the kernel wrote."""


class Observer:
    checkpoint_key: str | None = None
    """Name of the observer's state in a checkpoint (:mod:`ehsm.execution.checkpoint`); None for an observer without
    state that matters to the results (the progress display)."""
    every_step = True
    """False when ``step_complete`` may be called once after a run of several steps instead of after each of them
    (a progress display)."""

    def phase(self, text: str) -> None: pass
    def start(self, execution) -> None: pass

    def checkpoint_state(self) -> dict:
        """The observer's state (JSON values and numpy arrays) at a communication point."""
        return {}

    def resume(self, execution, state: dict | None) -> None:
        """Instead of :meth:`start` when the run continues from a checkpoint: take up ``state``."""
        self.start(execution)

    def step_complete(self, tick: int, t: float) -> None: pass

    def compiled_step(self, exchange) -> CompiledStep | str:
        """The per-step work of ``step_complete`` on ``exchange`` as a compiled kernel, or why there is none (a run
        of compiled steps is then not made while this observer works after every step). Asked before
        :meth:`start`, when the execution decides how the steps are made."""
        return f"the observer {type(self).__name__} works after every step"

    def finish(self, execution) -> None: pass
