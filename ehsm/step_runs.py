"""Runs of fixed steps in one compiled call.

Between two points where Python must act (an event, an input breakpoint, a checkpoint, a progress line, an
interrupt), a fixed-step schedule whose calls are a compiled call batch (:mod:`ehsm.call_batch`) repeats the same
work every step: the batch's calls, the check that every published output is finite, and the per-step work of
the observers ``ehsm run`` attaches, the recorder's row every ``decimation`` steps and the bond monitor's energy
accounts. Made from Python, that is still a handful of Python calls per step, which between real FMUs (whose own
code evicts the master's from the caches at every call) cost several times what they cost alone. A
:class:`StepRunner` hands the execution a whole run of up to :data:`RUN_STEPS` steps in one numba function.

Nothing changes in what is computed: the same calls in the same order, the same times (``start + tick * dt``),
the recorder's rows and the bond accounts by the same operations (the accounts by the monitor's own compiled step,
:func:`ehsm.observers.quality.bond_accounts`), so results are bit-identical to the step-by-step path
(tests/master/test_step_runs.py). A call that does not return OK ends the run after the last completed step and
goes through the slave's status check as in a single step (a Warning is recorded and the run goes on with the
rest of that step); an output that is not finite ends it after its step, before the observers see it, and the
execution reports it as it does after any step. Between runs, the execution handles events, breakpoints,
checkpoints, interrupts and the observers' Python work (the recorder's streamed CSV, the progress line).

When: the algorithm has call batches (:meth:`ehsm.algorithms.fixed.FixedStep.batch_phases`) of a single phase,
the run has no stop conditions, and every observer with per-step work is the recorder (Real variables), the bond
monitor or the progress display; :func:`build` says why not otherwise. The signals driving inputs must keep their
value over a run (:meth:`ehsm.scenario.signals.Signal.constant_span`): a run ends where one may change, so a signal that
declares no span (a ramp, a sine) makes runs of one step.
"""
from __future__ import annotations

import math

import numpy as np
from numba import njit

from .call_batch import I_STOP_OP, make_calls
from .observers.quality import bond_accounts

RUN_STEPS = 256
"""The most steps of one run: the execution looks at interrupts, wall-time checkpoints and progress between runs."""


@njit(cache=True)
def all_finite(Y) -> bool:
    """True when every entry of Y is finite: the check of the published outputs after every step. A compiled loop
    costs a fifth of ``isfinite(Y.sum())`` (the numpy reduction of a few dozen values is the dearer call) and has
    no false alarm when a sum of finite values overflows."""
    for k in range(Y.shape[0]):
        if not math.isfinite(Y[k]):
            return False
    return True


@njit(cache=True)
def run_steps(tick, k, start_op, t0, dt, macro, Y, U, I, F, refs, signs, has_store, acc, times, rec_idx, rec_cols,
              rec_buf, rec_state):
    """Up to k steps from ``tick`` (each ``macro`` ticks; the first from the batch's call ``start_op``): the calls,
    the finite check, the bond accounts (``refs.shape[1]`` bonds; ``times[0]`` the time of the last account) and
    the recorder's rows (``rec_state``: rows, decimation count, decimation or 0 without a recorder; ``times[1]``
    the time of its last row). Returns (steps completed with their observers' work, why it stopped: 0 all done,
    1 a call's status (the call's index in the batch's header), 2 an output not finite after the step that
    follows the completed ones)."""
    for j in range(k):
        tj = tick + j * macro
        r = make_calls(start_op if j == 0 else 0, t0 + tj * dt, Y, U, I, F)
        if r >= 0:
            I[I_STOP_OP] = r
            return j, 1
        t = t0 + (tj + macro) * dt
        if not all_finite(Y):
            return j, 2
        if refs.shape[1]:
            bond_accounts(Y, refs, signs, has_store, t - times[0], acc)
            times[0] = t
        if rec_state[2]:
            rec_state[1] += 1
            if rec_state[1] >= rec_state[2]:
                rec_state[1] = 0
                row = rec_state[0]
                rec_buf[row, 0] = t
                for c in range(rec_idx.shape[0]):
                    rec_buf[row, rec_cols[c]] = Y[rec_idx[c]]
                rec_state[0] += 1
                times[1] = t
    return k, 0


def _no_bonds():
    """The bond monitor's arrays (refs, signs, has_store, accounts) for no bond."""
    from .observers.quality import BondMonitor

    return (np.zeros((5, 0), dtype=np.intp), np.zeros((2, 0)), np.zeros(0, dtype=np.bool_),
            np.zeros((len(BondMonitor.ACCOUNTS), 0)))


class StepRunner:
    """Runs of steps of one call batch with the recorder and bond monitor given (either may be None)."""

    def __init__(self, execution, batch, recorder, bonds):
        self.ex, self.batch, self.rec, self.bonds = execution, batch, recorder, bonds
        alg = execution.algorithm
        self.stats = alg.stats
        self.macro = alg.macro
        tb = execution.timebase
        self.t0, self.dt = tb.start, tb.dt
        self.bond_args = ((bonds.refs, bonds.signs, bonds.has_store, bonds.accounts) if bonds is not None
                          else _no_bonds())
        self.times = np.zeros(2)
        if recorder is not None:
            (_, idx, cols), = recorder.groups or ((None, np.zeros(0, np.intp), np.zeros(0, np.intp)),)
            self.rec_idx, self.rec_cols = idx, cols
        else:
            self.rec_idx = self.rec_cols = np.zeros(0, dtype=np.intp)
        self.rec_state = np.zeros(3, dtype=np.int64)
        self.no_rows = np.zeros((0, 1))

    def _start(self, tick: int, j: int) -> float:
        """The start time of step j of a run from ``tick`` (TimeBase.time)."""
        return self.t0 + (tick + j * self.macro) * self.dt

    def __call__(self, tick: int, k: int) -> tuple[int, bool]:
        """Up to k steps from ``tick`` (fewer where a driving signal may change): returns (ticks advanced, whether
        the outputs of the last step are all finite). The observers are brought up to date before anything is
        raised: a failing call raises its SlaveError after the last completed step."""
        batch = self.batch
        until = batch.set_driven(self._start(tick, 0))
        if until < math.inf:
            k = max(1, min(k, math.ceil(((until - self.t0) / self.dt - tick) / self.macro)))
            while k > 1 and self._start(tick, k - 1) >= until:
                k -= 1
        rec, bonds, state, times = self.rec, self.bonds, self.rec_state, self.times
        rows = rec.n if rec is not None else 0
        if rec is not None:
            rec.reserve(k // rec.decimation + 1)
            state[:] = (rec.n, rec._count, rec.decimation)
        if bonds is not None:
            times[0] = bonds.t
        done, start_op, finite = 0, 0, True
        try:
            while done < k:
                n, why = run_steps(tick + done * self.macro, k - done, start_op, self.t0, self.dt, self.macro,
                                   batch.Y, batch.U, batch.I, batch.F, *self.bond_args, times, self.rec_idx,
                                   self.rec_cols, rec.buf if rec is not None else self.no_rows, state)
                done += n
                start_op = 0
                if why == 0:
                    break
                if why == 2:
                    done += 1
                    finite = False
                    break
                if done:
                    batch.stepped_to(self._start(tick, done - 1))
                op, t = int(batch.I[I_STOP_OP]), self._start(tick, done)
                batch.stepped_to(t, op)
                batch._status(op, t)                # a Warning returns: the rest of this step, then on
                start_op = op + 1
        finally:
            self.stats["steps"] += done
            self.ex.tick = tick + done * self.macro
            self.ex.time = self.t0 + self.ex.tick * self.dt
            if rec is not None:
                rec.rows_added(int(state[0]) - rows, int(state[1]), float(times[1]))
            if bonds is not None:
                bonds.t = float(times[0])
        if done:
            batch.stepped_to(self._start(tick, done - 1))
        return done * self.macro, finite


def build(execution, step_observers) -> tuple[StepRunner | None, str]:
    """A runner for this execution, or None and why it steps one step at a time."""
    from .observers import BondMonitor, Progress, Recorder

    alg = execution.algorithm
    batches = getattr(alg, "batches", None)
    if not batches:
        return None, "the calls are not batched"
    if len(batches) != 1:
        return None, "components step at different multiples of the step"
    if execution.system.experiment.stop_when:
        return None, "stop conditions are tested after every step"
    rec = bonds = None
    for ob in step_observers:
        if isinstance(ob, Recorder) and rec is None:
            if len(ob.groups) > 1 or (ob.groups and ob.groups[0][0] is not execution.exchange.Y["Real"]):
                return None, "the recorder records Integer or Boolean variables"
            rec = ob
        elif isinstance(ob, BondMonitor) and bonds is None:
            bonds = ob
        elif not isinstance(ob, Progress):
            return None, f"the observer {type(ob).__name__} works after every step"
    return StepRunner(execution, batches[0], rec, bonds), ""


def warm() -> None:
    """Compile (or load from numba's cache) the run kernel: an empty run, with the argument types of a real one."""
    from .call_batch import HEADER

    run_steps(0, 0, 0, 0.0, 1.0, 1, np.zeros(1), np.zeros(1), np.zeros(HEADER, dtype=np.int64), np.zeros(0),
              *_no_bonds(), np.zeros(2), np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp), np.zeros((0, 1)),
              np.zeros(3, dtype=np.int64))
