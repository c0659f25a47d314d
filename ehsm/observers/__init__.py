"""Observers of a run (libcosim vocabulary): called after every completed communication step.

Interface: ``phase(text)`` as each set-up phase begins (loading the FMUs, initialising), ``start(execution)`` once
after initialisation (the exchange holds the values at the start time), ``step_complete(tick, t)`` after each
step, ``finish(execution)`` once at the end, whatever the outcome. A run resumed from a checkpoint calls
``resume(execution, state)`` instead of ``start`` with what ``checkpoint_state()`` returned when it was written.
An observer whose per-step work a run of compiled steps can do says so with ``compiled_step()`` (its arrays and
its kernel, :class:`~ehsm.observers.base.CompiledStep`); one that may be called once per run of steps sets
``every_step = False``.

May import: base, slaves (ehsm.layers).
"""
from __future__ import annotations

from ehsm.observers.base import CompiledStep, Observer
from ehsm.observers.manifest import build_manifest
from ehsm.observers.progress import Progress
from ehsm.observers.quality import BondMonitor, compare_runs
from ehsm.observers.recorder import Recorder

__all__ = ["Observer", "CompiledStep", "Recorder", "Progress", "BondMonitor", "compare_runs", "build_manifest"]
