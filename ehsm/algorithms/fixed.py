"""Fixed communication step with per-slave step multiples (multirate): the schedule shared by Jacobi and
Gauss-Seidel.

A slave with step multiple m starts a step of m base steps when ``base_step % m == 0``; its inputs are sampled
then and held, and its outputs are published into the exchange when its step ends (``(base_step + 1) % m ==
0``). Between those instants the other slaves see its last outputs: sample and hold, as in libcosim.
"""
from __future__ import annotations

import math

from .base import Algorithm, Options


class FixedStep(Algorithm):
    """Shared schedule; ``macro`` is the number of ticks in one base step (1 unless used as a fallback).

    A subclass gives each phase's calls as operations (:data:`~ehsm.call_batch.PUSH`, ``STEP``, ``PULL`` on a
    slave index) to :meth:`batch_phases`; where every slave allows it, a phase is then made by one compiled call
    batch (:mod:`ehsm.call_batch`, ``batches[phase]``), else ``batches`` is None and ``calls_in_python`` says why."""

    supports_step_multiples = True
    batches: list | None = None
    calls_in_python = "not batched"

    def __init__(self, options: Options | dict | None = None, macro: int = 1):
        super().__init__(options)
        self.macro = macro

    def setup(self, exchange, slaves, timebase, plan):
        super().setup(exchange, slaves, timebase, plan)
        m = plan.multiples
        self.period = math.lcm(*m) if m else 1
        self.h = [mi * self.macro * timebase.dt for mi in m]
        n = len(slaves)
        self.starts = [tuple(i for i in range(n) if ph % m[i] == 0) for ph in range(self.period)]
        self.ends = [tuple(i for i in range(n) if (ph + 1) % m[i] == 0) for ph in range(self.period)]

    def batch_phases(self, ops_per_phase: list[list[tuple[int, int]]], stepping) -> None:
        """One call batch per phase of the schedule, or none (``calls_in_python`` then says why). ``stepping``: the
        ``do_step`` that steps with them; a subclass that replaces it steps its own way and gets no batch."""
        from ..call_batch import build

        if type(self).do_step is not stepping:
            self.batches, self.calls_in_python = None, f"{type(self).__name__} has its own do_step"
            return
        batches = []
        for ops in ops_per_phase:
            batch, why = build(self.ex, ops, self.h)
            if batch is None:
                self.batches, self.calls_in_python = None, why
                return
            batches.append(batch)
        self.batches, self.calls_in_python = batches, ""

    def batched_step(self, tick: int) -> int:
        """The step from ``tick`` by the phase's call batch (inputs held: nothing to restart at a breakpoint)."""
        tb = self.tb
        self.batches[(tick // self.macro) % self.period](tb.start + tick * tb.dt)   # TimeBase.time, inlined
        self.stats["steps"] += 1
        return self.macro

    def calls(self) -> str:
        return "compiled batch per step" if self.batches else f"python per call: {self.calls_in_python}"
