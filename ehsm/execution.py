"""Execution: the facade that ties a validated system, its slaves, an algorithm, the scenario events and the
observers together, and runs it from start to stop (or to a stop condition, a failure or an interrupt).

Nothing is lost on failure: :meth:`Execution.run` never raises for a slave or algorithm failure; it returns an
:class:`ExecutionResult` with status ``failed`` and the error, the observers keep everything up to the last
completed step.
"""
from __future__ import annotations

import bisect
import time
from dataclasses import dataclass

from . import algorithms as algs
from .errors import AlgorithmError, SlaveError


@dataclass
class ExecutionResult:
    status: str  # completed | stopped | failed | interrupted
    reason: str
    time: float
    steps: int
    wall_time: float
    error: dict | None = None
    message: str = ""


class Execution:
    def __init__(self, system, observers=(), algorithm: algs.Algorithm | None = None):
        self.system = system
        self.observers = list(observers)
        exp = system.experiment
        self.algorithm = algorithm or algs.create(exp)
        dt = algs.tick_length(exp)
        self.timebase = algs.TimeBase(exp.start, dt, int(round((exp.stop - exp.start) / dt)))
        self.slaves = []
        self.exchange = None
        self.time = exp.start
        self.tick = 0
        self.interrupted = False

    def observed(self):
        s = self.system
        refs = list(s.recording.variables)
        for b in s.bonds:
            refs += [b.a.effort, b.a.flow, b.b.effort, b.b.flow]
        from .system import VarRef
        refs += [VarRef(*c.variable.split(".", 1)) for c in s.experiment.stop_when]
        return refs

    def settings(self) -> dict:
        exp = self.system.experiment
        return {"algorithm": exp.algorithm, "options": exp.options, "start": exp.start, "stop": exp.stop,
                "step": exp.step, "tick": self.timebase.dt, "ticks": self.timebase.n_ticks,
                "tolerance": exp.tolerance,
                "step_multiples": {n: c.step_multiple for n, c in self.system.components.items()},
                "order": [list(self.system.components)[i] for i in self.plan.order] if self.exchange else None,
                "notes": list(self.algorithm.notes)}

    def _instantiate(self):
        exp = self.system.experiment
        for comp in self.system.components.values():
            s = comp.create_slave()
            self.slaves.append(s)
            s.instantiate()
            s.setup_experiment(exp.start, exp.stop, exp.tolerance)
            if comp.parameters:
                s.set_values(comp.parameters)
            s.enter_initialization()
            s.exit_initialization()

    def _apply_event(self, ev):
        names = list(self.system.components)
        by_comp = {}
        for ref, value in ev.assignments.items():
            by_comp.setdefault(ref.component, {})[ref.variable] = value
        for comp, values in by_comp.items():
            self.slaves[names.index(comp)].set_values(values)

    def run(self) -> ExecutionResult:
        wall0 = time.perf_counter()
        tb, alg, sysm = self.timebase, self.algorithm, self.system
        status, reason, error, message = "completed", f"reached stop time {sysm.experiment.stop:g} s", None, ""
        started = []
        try:
            self._instantiate()
            self.exchange = algs.Exchange(sysm, self.slaves, self.observed())
            self.plan = algs.make_plan(sysm, self.exchange)
            alg.setup(self.exchange, self.slaves, tb, self.plan)
            alg.initialize(0)
            events = [(tb.tick_at_or_after(e.time), e) for e in sysm.events]
            while events and events[0][0] == 0:
                self._apply_event(events.pop(0)[1])
            breaks = sorted({tb.tick_at_or_after(b) for i in sysm.inputs for b in i.signal.breakpoints()}
                            | {k for k, _ in events} | {tb.n_ticks})
            stops = []
            for c in sysm.experiment.stop_when:
                _, idx = self.exchange.index[c.variable]
                stops.append((c, c.compile(self.exchange.Y[self.exchange.index[c.variable][0]], idx)))
            for ob in self.observers:
                ob.start(self)
                started.append(ob)
            step_obs = tuple(ob.step_complete for ob in self.observers)
            n, tick = tb.n_ticks, 0
            next_event = events[0][0] if events else n + 1
            bi = bisect.bisect_right(breaks, 0)
            next_break = breaks[bi]
            do_step, time_of = alg.do_step, tb.time
            while tick < n:
                if tick >= next_event:
                    while events and events[0][0] <= tick:
                        self._apply_event(events.pop(0)[1])
                    next_event = events[0][0] if events else n + 1
                if tick >= next_break:
                    bi = bisect.bisect_right(breaks, tick)
                    next_break = breaks[bi]
                tick += do_step(tick, next_break - tick)
                self.tick = tick
                t = time_of(tick)
                self.time = t
                for f in step_obs:
                    f(tick, t)
                if stops:
                    hit = [c.text for c, test in stops if test()]
                    if hit:
                        status, reason = "stopped", f"stop condition {hit[0]!r} at t = {t:.9g} s"
                        break
                if self.interrupted:
                    status, reason = "interrupted", f"interrupted (SIGINT) at t = {t:.9g} s"
                    break
        except SlaveError as exc:
            status, reason, error, message = "failed", str(exc).splitlines()[0], exc.failure.as_dict(), str(exc)
        except AlgorithmError as exc:
            status, reason, error, message = "failed", str(exc), exc.as_dict(), str(exc)
        finally:
            for ob in started:
                try:
                    ob.finish(self)
                except Exception:
                    pass
            for s in self.slaves:
                try:
                    if status != "failed":
                        s.terminate()
                    s.free()
                except SlaveError as exc:
                    message += f"\nwhile shutting down: {exc}"
                except Exception as exc:
                    message += f"\nwhile shutting down '{s.name}': {exc}"
        return ExecutionResult(status, reason, self.time, int(alg.stats.get("steps", 0)),
                               time.perf_counter() - wall0, error, message)
