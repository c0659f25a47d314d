"""Observers of a run (libcosim vocabulary): called after every completed communication step.

Interface: ``phase(text)`` as each set-up phase begins (loading the FMUs, initialising), ``start(execution)`` once
after initialisation (the exchange holds the values at the start time), ``step_complete(tick, t)`` after each
step, ``finish(execution)`` once at the end, whatever the outcome. A run resumed from a checkpoint calls
``resume(execution, state)`` instead of ``start`` with what ``checkpoint_state()`` returned when it was written.
"""
from __future__ import annotations


class Observer:
    checkpoint_key: str | None = None
    """Name of the observer's state in a checkpoint (:mod:`ehsm.checkpoint`); None for an observer without state
    that matters to the results (the progress display)."""

    def phase(self, text: str) -> None: pass
    def start(self, execution) -> None: pass

    def checkpoint_state(self) -> dict:
        """The observer's state (JSON values and numpy arrays) at a communication point."""
        return {}

    def resume(self, execution, state: dict | None) -> None:
        """Instead of :meth:`start` when the run continues from a checkpoint: take up ``state``."""
        self.start(execution)

    def step_complete(self, tick: int, t: float) -> None: pass
    def finish(self, execution) -> None: pass


from .manifest import build_manifest  # noqa: E402
from .progress import Progress  # noqa: E402
from .quality import BondMonitor, compare_runs  # noqa: E402
from .recorder import Recorder  # noqa: E402

__all__ = ["Observer", "Recorder", "Progress", "BondMonitor", "compare_runs", "build_manifest"]
