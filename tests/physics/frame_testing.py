"""The compiled step of a subsystem kind against its Python step (ehsm_physics.frame): the tools of the tests.

Two instances of the same kind with the same parameters: one advanced by ``Subsystem.step`` (the reference), one by
the kind's ``frame_step`` on its frame, given the same inputs at every communication point. After every step both
frames agree bit for bit: t, hwork, u, y, x, p, atol, the slots, the integrator's work and stats (everything but
the saved section, which only the compiled step uses); so do the return codes (a step refused or failed in one is
refused or failed in the other, with the frame unchanged).
"""
from __future__ import annotations

import ctypes

import numpy as np

from ehsm_physics import frame
from ehsm_physics.component import PhysicsError


def comparable(model) -> np.ndarray:
    """The float frame without its saved section."""
    _, _, _, _, _, _, extra, saved, _, _, _ = frame.views(model.frame, model.frame_ints)
    start = (saved.ctypes.data - model.frame.ctypes.data) // 8
    return np.concatenate([model.frame[:start], model.frame[start + saved.size:]])


def kept_by_a_failed_step(model) -> np.ndarray:
    """What a step refused or failed leaves as it was: the float frame without its saved section, the integrator's
    work array (scratch, which a failed integration leaves changed on either path) and its tolerances (which a step
    may set for itself: the motor's step-volume tolerances follow the step size)."""
    _, _, _, _, _, atol, _, saved, work, _, _ = frame.views(model.frame, model.frame_ints)
    f = model.frame

    def offset(view) -> int:
        return (view.ctypes.data - f.ctypes.data) // 8
    return np.concatenate([f[:offset(atol)], f[offset(atol) + atol.size:offset(saved)],
                           f[offset(saved) + saved.size:offset(work)]])


def assert_same(reference, compiled, where: str) -> None:
    """Both frames equal bit for bit (a NaN where both have the same NaN, 0.0 and -0.0 told apart)."""
    a, b = comparable(reference), comparable(compiled)
    if not np.array_equal(a.view(np.int64), b.view(np.int64)):
        k = np.flatnonzero(a.view(np.int64) != b.view(np.int64))
        raise AssertionError(f"{where}: frames differ at {k[:8].tolist()}: python {a[k[:4]].tolist()}, compiled "
                             f"{b[k[:4]].tolist()}")
    head = frame.HEADER
    assert np.array_equal(reference.frame_ints[head:], compiled.frame_ints[head:]), f"{where}: stats or iwork differ"


def set_compiled_inputs(model, u) -> None:
    """What the FMU's compiled path does on fmi2SetReal and the next fmi2GetReal: u, then the outputs when the kind
    has direct feedthrough."""
    model.u[:] = u
    model.frame_ints[frame.H_DIRTY] = 1
    kind = type(model)
    if kind.frame_outputs is not None:
        assert kind.frame_outputs(model.frame, model.frame_ints) == frame.STEP_OK


def step_both(reference, compiled, t: float, H: float) -> bool:
    """One step of each; True when both took it, False when both refused it (frames then as before)."""
    before = kept_by_a_failed_step(compiled).copy()
    try:
        reference.step(t, H)
        took = True
    except PhysicsError:
        took = False
    code = type(compiled).frame_step(t, H, compiled.frame, compiled.frame_ints)
    assert (code == frame.STEP_OK) == took, f"t = {t!r}, H = {H!r}: python {'took' if took else 'refused'} the " \
                                             f"step, the compiled step returned {code}"
    if not took:
        assert np.array_equal(kept_by_a_failed_step(compiled).view(np.int64), before.view(np.int64)), \
            "a refused compiled step changed the frame"
    return took


def run_both(make, inputs, steps) -> tuple:
    """``make()`` twice; then for each (t, H) of ``steps`` the inputs ``inputs(k, reference)`` set on both and a
    step of each, the frames compared after every one. Returns the two instances."""
    reference, compiled = make(), make()
    assert_same(reference, compiled, "after construction")
    for k, (t, H) in enumerate(steps):
        u = np.asarray(inputs(k, reference), dtype=np.float64)
        reference.set_inputs(u)
        set_compiled_inputs(compiled, u)
        assert_same(reference, compiled, f"inputs of step {k}")
        step_both(reference, compiled, t, H)
        assert_same(reference, compiled, f"step {k} (t = {t!r}, H = {H!r})")
    return reference, compiled


def c_step(model, t: float, H: float) -> int:
    """The kind's exported C entry (what the FMU binary calls) on the model's frame."""
    entry = frame.c_entry(type(model).frame_step)
    fn = ctypes.CFUNCTYPE(ctypes.c_int32, ctypes.c_double, ctypes.c_double, ctypes.c_void_p,
                          ctypes.c_void_p)(entry.address)
    return fn(t, H, model.frame.ctypes.data, model.frame_ints.ctypes.data)


def step_sequence(n: int, H: float, start: float = 0.0) -> list[tuple[float, float]]:
    """n communication points (t, step) from ``start``: steps of H with, among them, zero steps, slivers (H 1e-7,
    shorter than tlm.SLIVER of the last full step) and doubled steps."""
    t, out = start, []
    for k in range(n):
        h = 0.0 if k % 97 == 13 else (H * 1e-7 if k % 89 == 5 else (2 * H if k % 31 == 7 else H))
        out.append((t, h))
        t += h
    return out
