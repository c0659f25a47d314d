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
    """Shared schedule; ``macro`` is the number of ticks in one base step (1 unless used as a fallback)."""

    supports_step_multiples = True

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
