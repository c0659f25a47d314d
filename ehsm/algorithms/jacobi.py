"""Jacobi: every slave steps from the same communication point with the inputs the others published there."""
from __future__ import annotations

from .fixed import FixedStep


class Jacobi(FixedStep):
    """Gather and set every due slave's inputs from the outputs at t, step them all, then publish outputs.
    First order in the communication step (inputs held constant over the step)."""

    name = "jacobi"
    libcosim_fixed_step = True

    def do_step(self, tick, limit):
        ph = (tick // self.macro) % self.period
        t = self.tb.time(tick)
        ex, sl, h = self.ex, self.slaves, self.h
        starts = self.starts[ph]
        for i in starts:
            ex.push(i, t)
        for i in starts:
            sl[i].do_step(t, h[i])
        for i in self.ends[ph]:
            ex.pull(i)
        self.stats["steps"] += 1
        return self.macro
