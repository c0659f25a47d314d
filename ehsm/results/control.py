"""Control summary: the step response of every closed loop of a run, from the model descriptions and the wiring.

A **closed-loop axis** is found, never declared, and the rule knows no physics: a component C (the controller)
with an input ``r`` driven by a scenario ``[[inputs]]`` step signal (the set point) and exactly one input ``f`` of
the same unit and quantity connected from an output ``y`` of another component (the feedback), where C's outputs
reach y's component through the connections (the loop is closed). The response is ``y`` as ``f`` sees it (with
the connection's factor and offset) and must be recorded. Its metrics against the step (:mod:`ehsm.results.metrics`:
rise, overshoot, settling time in a 2 % band, steady error) and a limit-cycle detector give a verdict: ``warn``
when the axis does not settle inside the band by the end of the run or keeps oscillating, else ``ok``.

Limit cycle: from the response's first arrival at the target, the response minus its mean swings across
+-half its peak-to-peak excursion at least :data:`MIN_SWINGS` times, that excursion is above
:data:`NOISE` x the band, and the swing of that window's second half is at least :data:`SUSTAINED` x that of its
first (an oscillation that does not die out; ``growing`` above :data:`GROWING` x). Its amplitude is half the
peak-to-peak swing of that second half, its period twice the mean time between swings.
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np

from ehsm.results.metrics import crossing_time, step_metrics

BAND = 0.02
"""Settling band, a fraction of the step."""
MIN_SWINGS = 4
"""Alternate crossings of +-half the excursion for an oscillation (two periods)."""
NOISE = 0.1
"""An excursion below this fraction of the band is not an oscillation."""
SUSTAINED = 0.5
"""The swing of the window's second half over its first's at or above which the oscillation is not dying out."""
GROWING = 1.25
"""... and above which it is growing (an unstable loop rather than a limit cycle)."""


def closed_loops(system) -> list[dict]:
    """The closed-loop axes of a system (module docstring): controller, set point, feedback input, response and
    the connection's factor and offset, with the step signal."""
    from ehsm.scenario.signals import Step

    feeds = {c.dst: c for c in system.connections}
    reach: dict[str, set[str]] = {}
    for c in system.connections:
        reach.setdefault(c.src.component, set()).add(c.dst.component)

    def reaches(a: str, b: str) -> bool:
        seen, todo = {a}, deque([a])
        while todo:
            for n in reach.get(todo.popleft(), ()):
                if n == b:
                    return True
                if n not in seen:
                    seen.add(n)
                    todo.append(n)
        return False

    def same_kind(u, v) -> bool:
        return u.unit == v.unit and (u.quantity is None or v.quantity is None or u.quantity == v.quantity)

    loops = []
    for inp in system.inputs:
        if not isinstance(inp.signal, Step):
            continue
        name = inp.target.component
        info = system.components[name].info
        sp = info.variables[inp.target.variable]
        fb = [c for dst, c in feeds.items() if dst.component == name and c.src.component != name
              and same_kind(info.variables[dst.variable], sp) and reaches(name, c.src.component)]
        if len(fb) == 1:
            c = fb[0]
            loops.append({"controller": name, "set_point": str(inp.target), "feedback": str(c.dst),
                          "response": str(c.src), "factor": c.factor, "offset": c.offset, "unit": sp.unit or "",
                          "step": inp.signal})
    return loops


def limit_cycle(t: np.ndarray, y: np.ndarray, t_step: float, target: float, size: float) -> dict:
    """The limit-cycle test of the module docstring on ``y(t)`` from its first arrival at ``target`` after
    ``t_step`` (from half way between the step and the end if it never arrives); ``size``: |step|."""
    first = crossing_time(t, y, target, t_step)
    keep = t >= (first if math.isfinite(first) else t_step + 0.5 * (t[-1] - t_step))
    tw, d = t[keep], y[keep] - np.mean(y[keep])
    none = {"detected": False, "amplitude": 0.0, "period": math.nan, "growing": False}
    if tw.size < 8:
        return none
    amp = 0.5 * float(np.ptp(d))
    if not amp > NOISE * BAND * size:
        return {**none, "amplitude": amp}
    side, times = 0, []
    for tk, dk in zip(tw, d):
        s = 1 if dk > 0.5 * amp else -1 if dk < -0.5 * amp else 0
        if s and s != side:
            if side:
                times.append(tk)
            side = s
    q = tw.size // 2
    early, late = float(np.ptp(d[:q])), float(np.ptp(d[q:]))
    detected = len(times) >= MIN_SWINGS and late >= SUSTAINED * early
    period = 2.0 * float(np.mean(np.diff(times))) if len(times) >= 2 else math.nan
    return {"detected": bool(detected), "amplitude": 0.5 * late if detected else amp,
            "period": period if detected else math.nan, "growing": bool(detected and late > GROWING * early)}


def control_summary(system, recorder) -> list[dict]:
    """One entry per closed-loop axis (quality.json ``control``): the loop, its metrics and its verdict; an axis
    whose response is not recorded or whose step lies outside the record is listed with the reason."""
    out = []
    t = recorder.column("time") if recorder.n else np.zeros(0)
    for loop in closed_loops(system):
        step = loop.pop("step")
        entry = {**loop, "step_time": step.time, "target": step.after}
        if loop["response"] not in recorder.variables:
            out.append({**entry, "verdict": None, "skipped": f"'{loop['response']}' is not recorded"})
            continue
        if t.size < 2 or not t[-1] > step.time:
            out.append({**entry, "verdict": None, "skipped": f"the record ends before the step at {step.time:g} s"})
            continue
        y = loop["factor"] * recorder.column(loop["response"]) + loop["offset"]
        try:
            m = step_metrics(t, y, step.after, step.time, band=BAND)
        except ValueError as exc:
            out.append({**entry, "verdict": None, "skipped": str(exc)})
            continue
        size = abs(step.after - float(np.interp(step.time, t, y)))
        cycle = limit_cycle(t, y, step.time, step.after, size)
        settled = math.isfinite(m.settling_time) and not cycle["detected"]
        out.append(_json_safe({**entry, "band": BAND, **m.as_dict(), "limit_cycle": cycle,
                               "verdict": "ok" if settled else "warn"}))
    return out


def _json_safe(d: dict) -> dict:
    """nan (a metric that does not exist for the record) as None: quality.json stays standard JSON."""
    return {k: _json_safe(v) if isinstance(v, dict) else None if isinstance(v, float) and math.isnan(v) else v
            for k, v in d.items()}


def _ms(x: float | None) -> str:
    return "none" if x is None else f"{1e3 * x:.3g} ms"


def control_line(e: dict) -> str:
    """One line of ``ehsm run`` for an entry of :func:`control_summary`."""
    head = (f"control '{e['controller']}' ({e['response']} follows the step of {e['set_point']} to "
            f"{e['target']:g} {e['unit']} at {e['step_time']:g} s)").replace(" )", ")")
    if e.get("skipped"):
        return f"{head}: not assessed: {e['skipped']}"
    u = f" {e['unit']}" if e["unit"] else ""
    lc = e["limit_cycle"]
    if lc["detected"]:
        kind = "growing oscillation" if lc["growing"] else "limit cycle"
        why = f"does not settle: {kind} of amplitude {lc['amplitude']:.3g}{u}, period {_ms(lc['period'])}; "
    elif e["settling_time"] is None:
        why = f"does not settle within {e['band']:.0%} of the step by the end of the run ({_ms(e['horizon'])}); "
    else:
        why = ""
    steady = ("no steady state" if lc["detected"] else f"steady error {e['steady_state_error']:.3g}{u} "
              f"({e['steady_state_error_rel']:.2%} of the step)")
    return (f"{head}: {e['verdict']}: {why}rise {_ms(e['rise_time'])}, overshoot {e['overshoot']:.2%}, settling "
            f"{_ms(e['settling_time'])}, {steady}")
