"""The monolithic baselines of bench/cosim.py and the search for the tolerance at which each matches a target error.

Both solve :class:`ehsm_physics.reference.ReferenceModel` (one axis, HPS supply, PID) through the same compiled
right-hand side, :func:`ehsm_physics.reference.reference_rhs`, piecewise between the set-point step's jump:

- ``radau``: scipy's ``solve_ivp`` Radau (:meth:`ReferenceModel.simulate_scipy`), the solver of the ground truth;
- ``cvode``: SUNDIALS CVODE (scikit-sundae: the integrator, its Newton iteration and dense linear algebra in C, the
  Jacobian by CVODE's own finite differences), BDF of order at most 2. The order is capped because BDF of order 3-5
  is not A-stable: on this model's lightly damped hydraulic modes CVODE's default order 5 drives the step down to
  nanoseconds right after the set-point step and does not get much further. The right-hand side is the same numba
  function; CVODE calls it through scikit-sundae's Python callback (:func:`cvode_rhs`), which adds a Python call's
  overhead to each call of the kernel.

:func:`matched_rtol` searches the rtol, both ways from a start, until a solve's max angle error is within
``MATCH_BAND`` of a target (the master's): each solver gets its own.
"""
from __future__ import annotations

import contextlib
import io
import math
import signal
import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np

STEP_TIME = 0.05
"""Time of the 1 rad set-point step, s."""
HPS = {"D_p": 1.5e-5, "p_cr": 195e5}
PID = {"K_fb": 0.1}
DT_OUT = 1e-3
ATOL_SCALE = 1e-2
"""Absolute tolerances: the model's own (:attr:`ReferenceModel.atol`) times this, for both solvers (Radau's
default in :meth:`ReferenceModel.simulate_scipy`)."""
CVODE_MAX_ORDER = 2
CVODE_MAX_STEPS = 20000
"""CVODE's steps per output interval (1 ms) before it gives up: 50 ns steps are a collapse, not a solve."""
MATCH_BAND = 0.2
"""A solve matches when its error is within 20 % of the target."""
RTOL_LIMITS = (1e-12, 1e-1)
SEARCH_FACTOR = 10.0
"""Step of the search in rtol until the target is bracketed; then bisection in log rtol."""
MAX_TRIES = 8
START_RTOL = {"radau": 1e-5, "cvode": 1e-6}
"""Where bench/cosim.py starts each solver's search (:func:`matched_rtol` goes both ways from there)."""
BUDGET_FACTOR = 3.0
"""A search's try slower than this many ground-truth solves is abandoned: nobody would choose it."""


def inputs(t: float) -> tuple[float, float, float]:
    """Open-loop current, angle set point and load torque at time t: the 1 rad step at STEP_TIME."""
    return 0.0, (1.0 if t >= STEP_TIME else 0.0), 0.0


def grid(stop: float) -> np.ndarray:
    return np.linspace(0.0, stop, int(round(stop / DT_OUT)) + 1)


def angle_error_pct(theta: np.ndarray, theta_ref: np.ndarray) -> float:
    """Max over the grid of |theta - theta_ref|, in % of |theta_ref| at the end."""
    n = min(len(theta), len(theta_ref))
    return float(np.max(np.abs(theta[:n] - theta_ref[:n])) / abs(theta_ref[n - 1]) * 100.0)


def model():
    from ehsm_physics.reference import ReferenceModel

    return ReferenceModel(controller="PID", supply="hps", hps_params=HPS, controller_params=PID)


@dataclass
class Solve:
    """One monolithic solve: wall time (model built and kernels loaded before the clock starts), the angle on the
    1 ms grid, right-hand-side calls as the solver counts them (both leave out their finite-difference Jacobians'
    calls)."""

    solve_s: float
    theta: np.ndarray
    rhs_calls: int


class SolveFailed(Exception):
    """The solver gave up (its message says why)."""


def radau(stop: float, rtol: float) -> Solve:
    m = model()
    t0 = time.perf_counter()
    tr = m.simulate_scipy(stop, DT_OUT, inputs, method="Radau", rtol=rtol, atol_scale=ATOL_SCALE,
                          breakpoints=(STEP_TIME,))
    return Solve(time.perf_counter() - t0, tr["theta"], m.scipy_nfev)


def cvode_rhs(u: np.ndarray, p: np.ndarray) -> Callable[[float, np.ndarray, np.ndarray], None]:
    """The model's right-hand side in scikit-sundae's form ``f(t, y, yp)`` at inputs ``u``: ``y`` copied into a
    writable buffer (CVODE hands it read-only; numba would compile a second specialisation for that)."""
    from ehsm_physics.reference import N_STATES, reference_rhs

    x = np.empty(N_STATES)

    def rhs(t, y, yp):
        x[:] = y
        reference_rhs(t, x, u, p, yp)

    return rhs


def cvode(stop: float, rtol: float) -> Solve:
    from ehsm_physics.reference import X_THETA
    from sksundae.cvode import CVODE

    m = model()
    t_out = grid(stop)
    t0 = time.perf_counter()
    x = m.initial_state()
    theta = np.empty(len(t_out))
    theta[0] = x[X_THETA]
    calls = 0
    edges = [0.0] + [STEP_TIME] * (0.0 < STEP_TIME < stop) + [float(t_out[-1])]
    for a, b in zip(edges[:-1], edges[1:]):
        u = np.asarray(inputs(0.5 * (a + b)), dtype=np.float64)
        mask = (t_out > a) & (t_out <= b)
        solver = CVODE(cvode_rhs(u, m.p), method="BDF", max_order=CVODE_MAX_ORDER, rtol=rtol,
                       atol=m.atol * ATOL_SCALE, max_num_steps=CVODE_MAX_STEPS)
        tspan = np.concatenate([[a], t_out[mask]])
        said = io.StringIO()
        with contextlib.redirect_stdout(said):    # scikit-sundae prints SUNDIALS' errors on stdout (--json's)
            sol = solver.solve(tspan, x)
        if not sol.success:
            why = said.getvalue().strip().split("] ", 1)[-1] or sol.message
            if "mxstep" in why:
                why = f"{CVODE_MAX_STEPS} steps without reaching the next output time ({why.rstrip('.')})"
            raise SolveFailed(f"CVODE at rtol {rtol:g} gave up on [{a:g}, {b:g}] s: {why}")
        theta[mask] = sol.y[1:, X_THETA] if len(tspan) > 2 else sol.y[-1, X_THETA]   # two times: every step out
        x = sol.y[-1].copy()
        calls += sol.nfev
    return Solve(time.perf_counter() - t0, theta, calls)


SOLVERS = {"radau": radau, "cvode": cvode}
LABELS = {"radau": "scipy Radau", "cvode": "SUNDIALS CVODE (BDF order <= 2)"}


class _OverBudget(Exception):
    pass


def solve_within(solve: Callable[[float, float], Solve], stop: float, rtol: float, budget_s: float) -> Solve | str:
    """``solve(stop, rtol)``, or why not (a text): abandoned after ``budget_s`` of wall time (at loose tolerances
    both solvers can take minutes on this stiff, non-smooth model), or the solver's own failure."""
    def on_alarm(signum, frame):
        raise _OverBudget

    old = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, budget_s)
    try:
        return solve(stop, rtol)
    except _OverBudget:
        return f"abandoned after {budget_s:.3g} s"
    except SolveFailed as e:
        return str(e)
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, old)


@dataclass
class Match:
    """The result of :func:`matched_rtol`: the rtol to time, whether its error is within the band of the target
    (else ``note`` says what was reached instead), and every try (rtol, solve_s, max_angle_error_pct, rhs_calls, or
    ``failed`` with the reason)."""

    rtol: float | None
    matched: bool
    target_pct: float
    tries: list[dict] = field(default_factory=list)
    note: str = ""
    reason: str = ""
    """Not matched: why the search stopped."""

    @property
    def chosen(self) -> dict | None:
        return next((t for t in self.tries if t["rtol"] == self.rtol and "failed" not in t), None)


def matched_rtol(try_rtol: Callable[[float], dict], target_pct: float, start: float, *, band: float = MATCH_BAND,
                 max_tries: int = MAX_TRIES) -> Match:
    """Search rtol from ``start`` until ``try_rtol(rtol)``'s ``max_angle_error_pct`` is within ``band`` of
    ``target_pct``: loosen (too accurate) or tighten (too inaccurate) by SEARCH_FACTOR until the target is
    bracketed, then bisect in log rtol. A try that fails (a dict with ``failed``) counts as too inaccurate when a
    tighter try was too accurate (bisect towards it); with no such try the search stops, since tighter tolerances
    only get slower. At most ``max_tries`` tries, rtol within RTOL_LIMITS.

    Not matched: the rtol timed is the cheapest try (fewest right-hand-side calls: deterministic, where solve
    times jitter on a shared machine) at or below the band's top, else the most accurate one; ``note`` says what the
    search reached."""
    lo_band, hi_band = target_pct * (1.0 - band), target_pct * (1.0 + band)
    tries: list[dict] = []
    accurate = inaccurate = None            # the loosest too-accurate rtol, the tightest too-inaccurate or failed one
    rtol, why, failed = start, "", ""
    while len(tries) < max_tries:
        t = try_rtol(rtol)
        tries.append(t)
        if "failed" in t:
            if accurate is None:
                why = f"the try at rtol {rtol:g} failed ({t['failed']}) and tighter tolerances only get slower"
                break
            inaccurate, failed = rtol, t["failed"]
        elif lo_band <= t["max_angle_error_pct"] <= hi_band:
            return Match(rtol, True, target_pct, tries)
        elif t["max_angle_error_pct"] < lo_band:
            accurate = rtol
        else:
            inaccurate, failed = rtol, ""
        if inaccurate is None:
            rtol = accurate * SEARCH_FACTOR
        elif accurate is None:
            rtol = inaccurate / SEARCH_FACTOR
        else:
            rtol = math.sqrt(accurate * inaccurate)
            if inaccurate / accurate < 1.05:
                why = (f"tries fail from rtol {inaccurate:.3g} on ({failed}), the one at {accurate:.3g} is more "
                       "accurate" if failed else
                       f"the error jumps across the band between rtol {accurate:.3g} and {inaccurate:.3g}")
                break
        rtol = float(f"{rtol:.3g}")     # the rtol as printed is the rtol used (CVODE's error is erratic in rtol)
        if not RTOL_LIMITS[0] <= rtol <= RTOL_LIMITS[1]:
            why = f"the next rtol {rtol:g} is outside {RTOL_LIMITS[0]:g}-{RTOL_LIMITS[1]:g}"
            break
    else:
        why = f"{max_tries} tries"
    done = [t for t in tries if "failed" not in t]
    if not done:
        return Match(None, False, target_pct, tries, f"no try completed: {why}", why)
    good = [t for t in done if t["max_angle_error_pct"] <= hi_band]
    pick = min(good, key=lambda t: t["rhs_calls"]) if good else min(done, key=lambda t: t["max_angle_error_pct"])
    note = (f"not matched ({why}): no rtol gave an error within {band:.0%} of {target_pct:.3g} %; timed: rtol "
            f"{pick['rtol']:g}, error {pick['max_angle_error_pct']:.3g} %, the "
            + ("cheapest try at or below the target" if good else "most accurate try"))
    return Match(pick["rtol"], False, target_pct, tries, note, why)


def search(name: str, stop: float, target_pct: float, truth: np.ndarray, start: float, budget_s: float) -> Match:
    """:func:`matched_rtol` for solver ``name`` over ``stop`` s, errors against ``truth``, each try within
    ``budget_s``."""
    solve = SOLVERS[name]

    def try_rtol(rtol):
        got = solve_within(solve, stop, rtol, budget_s)
        if isinstance(got, str):
            return {"rtol": rtol, "failed": got}
        return {"rtol": rtol, "solve_s": got.solve_s, "max_angle_error_pct": angle_error_pct(got.theta, truth),
                "rhs_calls": got.rhs_calls}

    return matched_rtol(try_rtol, target_pct, start)
