"""bench/monolithic.py, the monolithic baselines of bench/cosim.py: the compiled baseline (SUNDIALS CVODE through
scikit-sundae) integrates the reference model's own right-hand side, and the matched search brackets its target from
either side, on stand-in error curves and on a real solver over a short run."""
from __future__ import annotations

import importlib.util
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from ehsm_physics.reference import (N_STATES, X_EHSV, X_J, X_OMEGA, X_PA, X_PB, X_PC, X_PS, X_THETA, X_XF,
                                    reference_rhs)

BENCH = Path(__file__).resolve().parents[2] / "bench"
_spec = importlib.util.spec_from_file_location("monolithic", BENCH / "monolithic.py")
mono = sys.modules.setdefault("monolithic", importlib.util.module_from_spec(_spec))
_spec.loader.exec_module(mono)


def states(m) -> list[np.ndarray]:
    """The initial state, then states away from it: supply charged, lines loaded apart, spool and shaft moving,
    controller states off zero."""
    x0 = m.initial_state()
    out = [x0]
    x = x0.copy()
    x[X_PS] = 195e5
    x[X_PA], x[X_PB] = 7.2e6, 6.4e6
    x[X_PC:X_PC + 9] = np.linspace(6.4e6, 7.2e6, 9)
    out.append(x.copy())
    x[X_EHSV + 2] = 2e-5        # spool displacement, m
    x[X_EHSV + 3] = 1e-2        # spool velocity, m/s
    x[X_THETA], x[X_OMEGA] = 0.3, 2.0
    x[X_J], x[X_XF] = 1e-3, 0.05
    out.append(x.copy())
    return out


def test_cvode_rhs_is_the_reference_models_rhs():
    m = mono.model()
    checked = 0
    for u in ([0.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 1.0, 5.0]):
        u = np.array(u)
        rhs = mono.cvode_rhs(u, m.p)
        for x in states(m):
            expected = np.empty(N_STATES)
            reference_rhs(0.1, x.copy(), u, m.p, expected)
            y = x.copy()
            y.flags.writeable = False                   # as CVODE hands it
            got = np.full(N_STATES, np.nan)
            rhs(0.1, y, got)
            assert np.all(np.isfinite(expected)) and np.any(expected != 0.0)
            np.testing.assert_array_equal(got, expected)
            checked += 1
    assert checked == 9


def power_law(scale: float = 0.3, exponent: float = 0.7, fails_above: float = math.inf, jump: float | None = None):
    """A stand-in try: error scale * (rtol / 1e-3) ** exponent %, cost falling with rtol; a failure above
    ``fails_above``; with ``jump``, the error steps from 1e-4 % to 1 % at that rtol."""
    calls = []

    def try_rtol(rtol):
        calls.append(rtol)
        if rtol > fails_above:
            return {"rtol": rtol, "failed": "stand-in failure"}
        err = (1e-4 if rtol < jump else 1.0) if jump else scale * (rtol / 1e-3) ** exponent
        return {"rtol": rtol, "solve_s": 1.0 - 0.05 * math.log10(rtol), "max_angle_error_pct": err,
                "rhs_calls": round(1000 - 100 * math.log10(rtol))}

    return try_rtol, calls


def within_band(err: float, target: float) -> bool:
    return abs(err / target - 1.0) <= mono.MATCH_BAND


def assert_brackets(match) -> None:
    """Replay the tries: each next rtol is looser than every too-accurate try so far and tighter than every
    too-inaccurate or failed one, and the search stops at the first try within the band."""
    accurate, inaccurate = 0.0, math.inf
    for k, t in enumerate(match.tries):
        assert accurate < t["rtol"] < inaccurate, (k, t["rtol"], accurate, inaccurate)
        if "failed" in t or t["max_angle_error_pct"] > match.target_pct * (1 + mono.MATCH_BAND):
            inaccurate = t["rtol"]
        elif t["max_angle_error_pct"] < match.target_pct * (1 - mono.MATCH_BAND):
            accurate = t["rtol"]
        else:
            assert match.matched and k == len(match.tries) - 1 and match.rtol == t["rtol"]
    if match.matched:
        assert within_band(match.chosen["max_angle_error_pct"], match.target_pct) and not match.note
    elif match.rtol is not None:
        assert match.note.startswith("not matched")
        done = [t for t in match.tries if "failed" not in t]
        good = [t for t in done if t["max_angle_error_pct"] <= match.target_pct * (1 + mono.MATCH_BAND)]
        assert match.chosen == (min(good, key=lambda t: t["rhs_calls"]) if good else
                                min(done, key=lambda t: t["max_angle_error_pct"]))


@pytest.mark.parametrize("start", [1e-7, 1e-1])
def test_search_brackets_from_either_side(start):
    target = 0.3 * (3.7e-4 / 1e-3) ** 0.7         # reached at rtol 3.7e-4, off the search's decade grid
    try_rtol, calls = power_law()
    match = mono.matched_rtol(try_rtol, target, start)
    assert match.matched
    assert_brackets(match)
    errors = [t["max_angle_error_pct"] for t in match.tries]
    assert min(errors) < target * (1 - mono.MATCH_BAND) and max(errors) > target * (1 + mono.MATCH_BAND)
    assert len(calls) <= mono.MAX_TRIES
    # the first steps go the right way: looser from too accurate, tighter from too inaccurate
    assert (calls[1] > calls[0]) == (errors[0] < target)


def test_failures_on_the_loose_side_are_bisected_and_not_matched_is_said():
    target = 0.3                                   # needs rtol 1e-3; every try above 2e-4 fails
    try_rtol, calls = power_law(fails_above=2e-4)
    match = mono.matched_rtol(try_rtol, target, 1e-6)
    assert not match.matched
    assert_brackets(match)
    assert "not matched" in match.note and "cheapest try at or below the target" in match.note
    assert match.rtol <= 2e-4 and match.chosen["max_angle_error_pct"] < target
    assert any("failed" in t for t in match.tries) and len(calls) <= mono.MAX_TRIES


def test_an_error_that_jumps_over_the_band_is_not_matched():
    try_rtol, _ = power_law(jump=3e-5)
    match = mono.matched_rtol(try_rtol, 0.01, 1e-5, max_tries=12)
    assert not match.matched and "the error jumps across the band" in match.note
    assert_brackets(match)
    assert match.chosen["max_angle_error_pct"] == 1e-4   # the cheapest try as accurate as the target


def test_a_failure_while_tightening_stops_the_search():
    try_rtol, calls = power_law(fails_above=0.0)     # every try fails
    match = mono.matched_rtol(try_rtol, 0.3, 1e-2)
    assert match.rtol is None and not match.matched and len(calls) == 1
    assert "tighter tolerances only get slower" in match.note


def test_cvode_search_on_a_short_run_brackets_from_either_side():
    """The real search on CVODE over 20 ms after the step, errors against the Radau ground truth, from a start far
    too accurate and from one too inaccurate for the target. CVODE's error is erratic in rtol here (two rtols a
    rounding apart can give errors two decades apart), so whether a target is matched is not asserted: the
    bracketing, the verdict and its figures are."""
    stop = 0.07
    truth = mono.radau(stop, 1e-8).theta
    for target, start in ((1e-3, 1e-7), (3e-4, 3e-5)):
        match = mono.search("cvode", stop, target, truth, start, budget_s=10.0)
        assert len(match.tries) >= 2                     # the start is outside the band: the search moved
        first = match.tries[0]["max_angle_error_pct"]
        assert (match.tries[1]["rtol"] > start) == (first < target)
        assert_brackets(match)
        again = mono.cvode(stop, match.rtol)            # the figure reported is the solve's own, reproducibly
        assert mono.angle_error_pct(again.theta, truth) == match.chosen["max_angle_error_pct"]


def test_performance_doc_states_the_search_as_the_code_runs_it():
    """docs/performance.md's description of (a) quotes the search's settings: they must be the code's."""
    text = " ".join((BENCH.parent / "docs" / "performance.md").read_text().split())
    in_words = {3.0: "three", 10.0: "tenfold"}
    assert mono.SEARCH_FACTOR in in_words and mono.BUDGET_FACTOR in in_words, "say the new factor in the doc and here"
    for quoted in (f"BDF of order at most {mono.CVODE_MAX_ORDER}", f"within {mono.MATCH_BAND * 100:g} %",
                   f"{in_words[mono.SEARCH_FACTOR]} steps until bracketed", f"at most {mono.MAX_TRIES} tries",
                   f"a try slower than {in_words[mono.BUDGET_FACTOR]} ground-truth solves abandoned"):
        assert quoted in text, f"docs/performance.md no longer says {quoted!r}: update its (a) paragraph"
