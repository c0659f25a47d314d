"""Compiled call batches: one communication step's FMI 2.0 calls, made by one compiled function.

A fixed-step schedule (Jacobi, Gauss-Seidel, inputs held) makes the same calls every step: per slave, gather its
connected inputs from the exchange (with the unit conversion) and ``fmi2SetReal`` them, ``fmi2DoStep``,
``fmi2GetReal`` its outputs into the exchange. Made from Python, each call costs a Python call, a ctypes argument
conversion and a status test, about 1 us, and the gather a numpy call: on the benchmark axis (four FMUs, twelve
calls per step) that was most of the master's own time per step. A :class:`CallBatch` makes the whole sequence in
one numba function through the FMUs' function pointers (the ones fmpy loaded), on the value references, buffers
and unit conversions the exchange already holds: the master's Python work per step is one call.

Nothing else changes. The values, their order and the calls are those of the Python path (results are
bit-identical: tests/master/test_call_batch.py). Every status still goes through the slave's status check (for an
FMU its choke point :meth:`ehsm.slave.FmuSlave._check`, given by :meth:`ehsm.slave.Slave.fmi2_calls`): the batch
stops at the first call that does not return OK and hands its status back; a Warning is recorded there and the
batch goes on from the next call, anything worse raises the slave's :class:`~ehsm.errors.SlaveError` with its log,
at the time of the failing call. The benchmarks' call timer (:func:`ehsm.slave.timed_calls`) is kept by the batch
(the clock read around each call) and the watchdog's call counter (``experiment.call_timeout``) counted by it.

Which slaves: those that give their FMI 2.0 entry points (:meth:`ehsm.slave.Slave.fmi2_calls`: in-process FMI 2.0
FMUs) and exchange Real values only. Anything else (FMI 3.0, mock or remote slaves, Integer or Boolean
connections, an input scheme that moves the inputs along the step) keeps the Python path; :func:`build` says why
and the run's manifest (``settings.calls``) says which path ran.
"""
from __future__ import annotations

import ctypes
import math

import numpy as np
from llvmlite import ir
from numba import njit, types
from numba.extending import intrinsic

PUSH, STEP, PULL = 0, 1, 2
"""Operations of a batch: set a slave's inputs, step it, read its outputs."""
FUNCTION = {PUSH: "fmi2SetReal", STEP: "fmi2DoStep", PULL: "fmi2GetReal"}

(COMPONENT, SET_REAL, GET_REAL, DO_STEP, IN_VRS, IN_OFFSET, IN_COUNT, GATHER_START, GATHER_END, CONVERT, OUT_VRS,
 OUT_OFFSET, OUT_COUNT, SLAVE_COLUMNS) = range(14)
"""Columns of the per-slave table of a batch (integers: addresses, offsets, counts)."""
(N_OPS, N_SLAVES, N_GATHER, CLOCK, STATUS, I_STOP_OP, COUNTER, TIMESPEC) = range(8)
HEADER = TIMESPEC + 2
"""The header of a batch's integer array: counts, the clock_gettime address (0: untimed), the status of the call
that stopped the batch and, for a run of steps (:mod:`ehsm.step_runs`), its index, the doStep counter, a
timespec (two words). Then the operations (n_ops x 2: operation, slave), the slave table (n_slaves x SLAVE_COLUMNS) and the gather (n_gather x 2: index in Y, index in U)."""

_I32, _F64 = ir.IntType(32), ir.DoubleType()
_PTR = ir.IntType(8).as_pointer()


@intrinsic
def _fmi2_values(typingctx, fn, component, vrs, n, values):
    """``fn(component, vrs, n, values)`` for fmi2SetReal / fmi2GetReal at the address ``fn``."""
    sig = types.int32(types.intp, types.intp, types.intp, types.intp, types.intp)

    def codegen(context, builder, signature, args):
        f, c, vr, count, val = args
        fnty = ir.FunctionType(_I32, [_PTR, _PTR, ir.IntType(64), _PTR])
        return builder.call(builder.inttoptr(f, fnty.as_pointer()),
                            [builder.inttoptr(c, _PTR), builder.inttoptr(vr, _PTR), count, builder.inttoptr(val, _PTR)])

    return sig, codegen


@intrinsic
def _fmi2_do_step(typingctx, fn, component, t, h):
    """``fn(component, t, h, fmi2True)`` for fmi2DoStep at the address ``fn`` (no rollback before t, as the Python
    path: :meth:`ehsm.slave.FmuSlave.do_step`)."""
    sig = types.int32(types.intp, types.intp, types.float64, types.float64)

    def codegen(context, builder, signature, args):
        f, c, t_, h_ = args
        fnty = ir.FunctionType(_I32, [_PTR, _F64, _F64, _I32])
        return builder.call(builder.inttoptr(f, fnty.as_pointer()),
                            [builder.inttoptr(c, _PTR), t_, h_, ir.Constant(_I32, 1)])

    return sig, codegen


@intrinsic
def _clock_gettime(typingctx, fn, timespec):
    """``fn(CLOCK_MONOTONIC, timespec)`` for libc's clock_gettime at the address ``fn`` (perf_counter's clock)."""
    sig = types.int32(types.intp, types.intp)

    def codegen(context, builder, signature, args):
        f, ts = args
        fnty = ir.FunctionType(_I32, [_I32, _PTR])
        return builder.call(builder.inttoptr(f, fnty.as_pointer()), [ir.Constant(_I32, 1), builder.inttoptr(ts, _PTR)])

    return sig, codegen


@njit(cache=True)
def _now(clock, io):
    _clock_gettime(clock, io.ctypes.data + 8 * TIMESPEC)
    return io[TIMESPEC] + 1e-9 * io[TIMESPEC + 1]


@njit(cache=True)
def make_calls(start, t, Y, U, I, F):
    """Make the calls ``start:`` of the step from t. ``I``: the integer array (header, operations, slave table,
    gather); ``F``: per slave [seconds, calls] inside the calls (timed when the header has a clock), then per slave
    the step, then per gathered input the unit conversion (factor, offset). Returns the index of the first call
    whose status is not OK (its status in the header), or -1. Called from Python for one step (:class:`CallBatch`)
    and from a compiled run of steps (:mod:`ehsm.step_runs`)."""
    n_ops, n, m, clock = I[N_OPS], I[N_SLAVES], I[N_GATHER], I[CLOCK]
    ops = I[HEADER:HEADER + 2 * n_ops].reshape((n_ops, 2))
    S = I[HEADER + 2 * n_ops:HEADER + 2 * n_ops + SLAVE_COLUMNS * n].reshape((n, SLAVE_COLUMNS))
    g0 = HEADER + 2 * n_ops + SLAVE_COLUMNS * n
    G = I[g0:g0 + 2 * m].reshape((m, 2))
    acc = F[:2 * n].reshape((n, 2))
    h = F[2 * n:3 * n]
    Gf = F[3 * n:3 * n + 2 * m].reshape((m, 2))
    ybase, ubase = Y.ctypes.data, U.ctypes.data
    t0 = 0.0
    for k in range(start, n_ops):
        op, s = ops[k, 0], ops[k, 1]
        if op == STEP:
            if clock:
                t0 = _now(clock, I)
            I[COUNTER] += 1
            st = _fmi2_do_step(S[s, DO_STEP], S[s, COMPONENT], t, h[s])
            I[COUNTER] += 1
        else:
            if op == PUSH:
                if S[s, CONVERT]:
                    for j in range(S[s, GATHER_START], S[s, GATHER_END]):
                        U[G[j, 1]] = Y[G[j, 0]] * Gf[j, 0] + Gf[j, 1]
                else:
                    for j in range(S[s, GATHER_START], S[s, GATHER_END]):
                        U[G[j, 1]] = Y[G[j, 0]]
                fn, vrs, count, values = S[s, SET_REAL], S[s, IN_VRS], S[s, IN_COUNT], ubase + 8 * S[s, IN_OFFSET]
            else:
                fn, vrs, count, values = S[s, GET_REAL], S[s, OUT_VRS], S[s, OUT_COUNT], ybase + 8 * S[s, OUT_OFFSET]
            if count == 0:
                continue
            if clock:
                t0 = _now(clock, I)
            st = _fmi2_values(fn, S[s, COMPONENT], vrs, count, values)
        if clock:
            acc[s, 0] += _now(clock, I) - t0
            acc[s, 1] += 1.0
        if st != 0:
            I[STATUS] = st
            return k
    return -1


_CLOCK: list = []


def _clock_address() -> int:
    if not _CLOCK:
        fn = ctypes.CDLL(None, use_errno=False).clock_gettime
        _CLOCK.append(ctypes.cast(fn, ctypes.c_void_p).value)
    return _CLOCK[0]


class CallBatch:
    """The calls ``ops`` (operation, slave index) of one step, bound to an exchange's buffers (:func:`build`).
    ``batch(t)`` makes them for the step from t: the driving signals of the inputs set are evaluated at t (again
    only when t leaves the span on which the last value holds), the stepped slaves' ``time`` is the end of their
    step afterwards. ``counter`` (a view of one word) counts the doStep entries and returns; ``times`` (slave: seconds, calls) the time inside the calls when ``timed``."""

    def __init__(self, ops, slaves, checks, h, table, gather, factors, driven, Y, U, timed: bool):
        ops = np.asarray(ops, dtype=np.int64).reshape(-1, 2)
        n = len(slaves)
        self.ops = ops
        self.slaves = slaves
        self.checks = checks
        self.h = [float(x) for x in h]
        self.driven = tuple([u, slot, signal, math.nan, math.nan] for u, slot, signal in driven)
        """Per input driven by a signal: its buffer, slot, signal and the span [since, until) on which the value set
        there holds (:meth:`ehsm.scenario.signals.Signal.constant_span`; the batch is the only writer of these slots
        while it runs, the exchange's Python path having set them last before the first step)."""
        self.stepped_at = tuple((slaves[s], self.h[s], k) for k, (op, s) in enumerate(ops.tolist()) if op == STEP)
        head = np.zeros(HEADER, dtype=np.int64)
        head[[N_OPS, N_SLAVES, N_GATHER, CLOCK]] = len(ops), n, len(gather), _clock_address() if timed else 0
        self.I = np.concatenate([head, ops.ravel(), table.ravel(), gather.ravel()]).astype(np.int64)
        self.F = np.concatenate([np.zeros(2 * n), self.h, factors.ravel()]).astype(np.float64)
        self.counter = self.I[COUNTER:COUNTER + 1]
        self.times = self.F[:2 * n].reshape(n, 2)
        self.Y, self.U = Y, U

    def __call__(self, t: float) -> None:
        self.set_driven(t)
        k = make_calls(0, t, self.Y, self.U, self.I, self.F)
        while k >= 0:
            self._status(k, t)
            k = make_calls(k + 1, t, self.Y, self.U, self.I, self.F)
        self.stepped_to(t)

    def set_driven(self, t: float) -> float:
        """Set the inputs driven by signals for a step from t; returns the time until which they all hold."""
        until = math.inf
        for d in self.driven:
            if not d[3] <= t < d[4]:
                d[0][d[1]] = d[2](t)
                d[3], d[4] = d[2].constant_span(t)
            until = min(until, d[4])
        return until

    def stepped_to(self, t: float, before: int | None = None) -> None:
        """The stepped slaves' time after the step from t (``before``: only the slaves whose doStep precedes call
        ``before``, the others still at the start of the step)."""
        for slave, h, op in self.stepped_at:
            if before is None or op < before:
                slave.time = t + h

    def _status(self, k: int, t: float) -> None:
        """Call ``k`` returned the header's status: through the slave's status check (a Warning is recorded, worse
        raises)."""
        op, s = (int(x) for x in self.ops[k])
        slave = self.slaves[s]
        detail = ""
        if op == STEP:
            slave.time = t
            detail = f"step size {self.h[s]:.6g} s"
        self.checks[s](int(self.I[STATUS]), FUNCTION[op], detail)


def build(exchange, ops, h) -> tuple[CallBatch | None, str]:
    """A batch of ``ops`` (operation, slave index) on ``exchange`` with slave i stepping over ``h[i]``, or None and
    the reason the calls stay in Python."""
    if exchange.scheme is not None:
        return None, "an input scheme sets the inputs over the step"
    slaves = exchange.slaves
    Y, U = exchange.Y["Real"], exchange.U
    n = len(slaves)
    table = np.zeros((n, SLAVE_COLUMNS), dtype=np.int64)
    gather, factors, driven, keep, checks = [], [], [], [], [None] * n
    timers, counters = set(), set()
    for s in sorted({s for _, s in ops}):
        slave = slaves[s]
        calls = slave.fmi2_calls()
        if calls is None:
            return None, f"'{slave.name}' gives no FMI 2.0 entry points (not an in-process FMI 2.0 FMU)"
        ins, outs = exchange.bindings_in[s], exchange.bindings_out[s]
        if set(ins) - {"Real"} or set(outs) - {"Real"}:
            return None, f"'{slave.name}' exchanges Integer or Boolean values"
        row = table[s]
        row[[COMPONENT, SET_REAL, GET_REAL, DO_STEP]] = calls[:4]
        checks[s] = calls.check
        row[GATHER_START] = row[GATHER_END] = len(gather)
        if "Real" in ins:
            binding = ins["Real"]
            vrs = np.array([slave.info.variables[x].vr for x in binding.names], dtype=np.uint32)
            keep.append(vrs)
            row[IN_VRS], row[IN_COUNT] = vrs.ctypes.data, len(vrs)
            row[IN_OFFSET] = _offset(binding.buffer, U)
            (_, idx, uc, fac, off, conv, drv, u, _), = exchange._push[s]
            if idx is not None:
                first = _offset(uc, U)
                gather += [(int(src), first + j) for j, src in enumerate(idx)]
                factors += [(float(a), float(b)) for a, b in zip(fac, off)]
            row[GATHER_END], row[CONVERT] = len(gather), bool(conv)
            driven += [(u, slot, sig) for slot, sig in drv]
        if "Real" in outs:
            binding = outs["Real"]
            vrs = np.array([slave.info.variables[x].vr for x in binding.names], dtype=np.uint32)
            keep.append(vrs)
            row[OUT_VRS], row[OUT_COUNT] = vrs.ctypes.data, len(vrs)
            row[OUT_OFFSET] = _offset(binding.buffer, Y)
        timers.add(id(slave.call_timer))
        counters.add(id(slave.call_counter))
    if len(timers) > 1 or len(counters) > 1:
        return None, "the slaves have different call timers or watchdogs"
    first = slaves[ops[0][1]] if len(ops) else None
    timer, counter = getattr(first, "call_timer", None), getattr(first, "call_counter", None)
    g = np.array(gather, dtype=np.int64).reshape(-1, 2)
    batch = CallBatch(ops, slaves, checks, h, table, g, np.array(factors, dtype=np.float64).reshape(-1, 2), driven,
                      Y, U, timer is not None)
    if timer is not None:
        timer.attach([s.name for s in slaves], batch.times)
    if counter is not None:
        counter.append(batch.counter)
    batch.keep = keep
    return batch, ""


def _offset(view: np.ndarray, base: np.ndarray) -> int:
    """Index in ``base`` of the first element of ``view`` (a contiguous view into it)."""
    k, r = divmod(view.ctypes.data - base.ctypes.data, base.itemsize)
    if r or not 0 <= k <= len(base) - len(view):
        raise ValueError("buffer is not a view into the exchange")
    return k


def warm() -> None:
    """Compile (or load from numba's cache) the batch kernel: an empty batch."""
    make_calls(0, 0.0, np.zeros(1), np.zeros(1), np.zeros(HEADER, dtype=np.int64), np.zeros(0))
