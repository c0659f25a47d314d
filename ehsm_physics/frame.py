"""A subsystem's frame: every number a communication step reads or changes, in one float64 and one int64 array.

Why. An FMU's compiled call path (the project's FMU binary, ``ehsm_build/native``) sets inputs, takes a step and
reads outputs without entering Python: it needs the subsystem's numbers at addresses that do not move, and one
compiled function per subsystem kind that takes the step on them (the kind's ``frame_step``, exported as a C
function by :func:`c_entry`). The subsystem's arrays (``u``, ``y``, ``x``, ``p``, ...) and the attributes a step
changes (:class:`Slot`) are views of the frame, so the Python path (``Subsystem.step``, the reference) and the
compiled path act on the same memory and either may take any step.

Float frame ``f``: ``t``, ``hwork[0:2]``, ``u``, ``y``, ``x``, ``p``, ``atol``, the slots (``extra``, the kind's
layout: :meth:`ehsm_physics.component.Subsystem.slot_layout`), the saved copy of what a step may change (``t``,
``hwork``, slots, ``x``, ``y``: restored when a step fails), the integrator's work array. Int frame ``i``: the
header (the lengths below, so that compiled code finds every section), the integrator's ``stats`` and ``iwork``.

A kind's ``frame_step(t, H, f, i) -> int32`` returns :data:`STEP_OK` after a step taken (``y`` updated, the
``dirty`` flag cleared) and anything else after a step refused (an illegal ``t`` or ``H``, an integrator failure,
an output not finite), with the frame as before the step (but for scratch the next step sets again: the integrator's
work, and tolerances a kind sets from the step size, both also left so by the Python step): the caller then takes
the step again on the Python path, which says why. A kind's step calls :func:`save` first, right after
:func:`legal_step`: a compiled exception later in the step (a division by zero) is then undone by the C entry, which
restores the frame and returns 0.
"""
from __future__ import annotations

import types as pytypes

import numpy as np
from numba import carray, cfunc, njit, types

# --- the int frame's header --------------------------------------------------------------------------------------
(H_FLEN, H_ILEN, H_NU, H_NY, H_NX, H_NP, H_NE, H_NW, H_NIW, H_NH, H_DIRTY, H_FEED, HEADER) = range(13)
"""Lengths of the float and int frames, of u, y, x, p, the slots, work and iwork; how many hwork entries the
integrator is given (1, or 2 for ``restart_at_first_substep``); the dirty flag (an input or tunable parameter was set
since the outputs were last computed); whether the kind has direct feedthrough (the outputs follow the inputs
between steps)."""
N_STATS = 4

STEP_OK = 1
"""What a compiled step or output update returns on success (0, a compiled exception's return, is a failure)."""
STEP_REFUSED = 2
"""An illegal step (t or H not finite, H negative): refused, nothing changed."""
STEP_FAILED = 3
"""The integrator failed or an output is not finite: the frame restored."""

SIGNATURE = types.int32(types.float64, types.float64, types.CPointer(types.float64), types.CPointer(types.int64))
"""The C signature of a kind's exported step: ``int32_t step(double t, double H, double* f, int64_t* i)``; the
exported output update has the same (``t`` and ``H`` unused)."""


def sizes(nu: int, ny: int, nx: int, np_: int, ne: int, nw: int, niw: int) -> tuple[int, int]:
    """Lengths of the float and int frames for these section lengths."""
    saved = 3 + ne + nx + ny
    return 3 + nu + ny + nx + np_ + nx + ne + saved + nw, HEADER + N_STATS + niw


def allocate(nu: int, ny: int, nx: int, np_: int, ne: int, nw: int, niw: int, nh: int, feedthrough: bool):
    """A zeroed float frame and an int frame with its header filled."""
    nf, ni = sizes(nu, ny, nx, np_, ne, nw, niw)
    f, i = np.zeros(nf), np.zeros(ni, dtype=np.int64)
    i[:HEADER] = (nf, ni, nu, ny, nx, np_, ne, nw, niw, nh, 0, int(feedthrough))
    return f, i


@njit(cache=True)
def views(f, i):
    """(hwork, u, y, x, p, atol, extra, saved, work, stats, iwork): the sections of a frame, as views."""
    nu, ny, nx, np_, ne, nw = i[H_NU], i[H_NY], i[H_NX], i[H_NP], i[H_NE], i[H_NW]
    o = 3
    u = f[o:o + nu]
    o += nu
    y = f[o:o + ny]
    o += ny
    x = f[o:o + nx]
    o += nx
    p = f[o:o + np_]
    o += np_
    atol = f[o:o + nx]
    o += nx
    extra = f[o:o + ne]
    o += ne
    saved = f[o:o + 3 + ne + nx + ny]
    o += 3 + ne + nx + ny
    work = f[o:o + nw]
    stats = i[HEADER:HEADER + N_STATS]
    iwork = i[HEADER + N_STATS:HEADER + N_STATS + i[H_NIW]]
    return f[1:1 + i[H_NH]], u, y, x, p, atol, extra, saved, work, stats, iwork


@njit(cache=True)
def save(f, i):
    """Copy what a step may change (t, hwork, the slots, x, y) into the saved section."""
    _, _, y, x, _, _, extra, saved, _, _, _ = views(f, i)
    saved[0], saved[1], saved[2] = f[0], f[1], f[2]
    ne, nx = extra.shape[0], x.shape[0]
    saved[3:3 + ne] = extra
    saved[3 + ne:3 + ne + nx] = x
    saved[3 + ne + nx:] = y


@njit(cache=True)
def restore(f, i):
    """Undo a step: t, hwork, the slots, x and y as :func:`save` kept them."""
    _, _, y, x, _, _, extra, saved, _, _, _ = views(f, i)
    f[0], f[1], f[2] = saved[0], saved[1], saved[2]
    ne, nx = extra.shape[0], x.shape[0]
    extra[:] = saved[3:3 + ne]
    x[:] = saved[3 + ne:3 + ne + nx]
    y[:] = saved[3 + ne + nx:]


@njit(cache=True)
def first_nonfinite(y):
    """Index of the first non-finite entry of y, or -1."""
    for k in range(y.shape[0]):
        if not np.isfinite(y[k]):
            return k
    return -1


@njit(cache=True)
def finish(f, i, y, ok=True):
    """The end of a kind's step: when ``ok`` and every output is finite, the dirty flag cleared and
    :data:`STEP_OK`; else the frame restored and :data:`STEP_FAILED`."""
    if ok and first_nonfinite(y) < 0:
        i[H_DIRTY] = 0
        return STEP_OK
    restore(f, i)
    return STEP_FAILED


@njit(cache=True)
def legal_step(t, H) -> bool:
    """What ``Subsystem.step`` accepts: t and H finite, H not negative."""
    return np.isfinite(t) and np.isfinite(H) and H >= 0.0


# --- the C entry points --------------------------------------------------------------------------------------------
def _step_entry(t, H, fp, ip):
    head = carray(ip, HEADER)
    f, i = carray(fp, head[H_FLEN]), carray(ip, head[H_ILEN])
    try:
        return frame_step(t, H, f, i)  # noqa: F821 - bound by c_entry
    except Exception:  # noqa: BLE001 - a compiled exception (a division by zero) must not leave half a step
        if legal_step(t, H):
            restore(f, i)
        return 0


def _outputs_entry(t, H, fp, ip):
    head = carray(ip, HEADER)
    try:
        return frame_outputs(carray(fp, head[H_FLEN]), carray(ip, head[H_ILEN]))  # noqa: F821 - bound by c_entry
    except Exception:  # noqa: BLE001 - the Python path computes the outputs again and says why
        return 0


_ENTRIES: dict = {}


def c_entry(function, outputs: bool = False):
    """The C function (:data:`SIGNATURE`) that calls a kind's compiled ``frame_step(t, H, f, i)`` (or, with
    ``outputs``, its ``frame_outputs(f, i)``) on the frame at the given addresses: a numba ``cfunc`` bound to that
    function, made once per process and stored in the persistent kernel cache (a copy of the template whose global
    is the function, as :func:`ehsm_physics.integrator.specialise` binds a right-hand side). Its ``address`` is what
    the FMU binary calls, without the interpreter."""
    key = (function, outputs)
    entry = _ENTRIES.get(key)
    if entry is None:
        template = _outputs_entry if outputs else _step_entry
        namespace = dict(globals())
        namespace["frame_outputs" if outputs else "frame_step"] = function
        copy = pytypes.FunctionType(template.__code__, namespace, template.__name__)
        py = function.py_func
        copy.__qualname__ = f"{template.__name__}[{py.__module__}.{py.__qualname__}]"
        entry = _ENTRIES[key] = cfunc(SIGNATURE, cache=True)(copy)
    return entry
