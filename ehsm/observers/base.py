"""The observer interface (see :mod:`ehsm.observers`): its own module so that the observers import it without
importing the package that imports them."""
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
