"""Property-based fuzzing of the FMUs through fmpy: random legal and illegal FMI call sequences, each run in
a supervised worker process (see ``fuzzlib``). Property: every call returns a status in OK..Error, never
fmi2Fatal, never a crash or a hang, and no value read with status OK is NaN or infinite (outputs and states are
also read after every accepted doStep).

The default run tries a fixed-seed sample of 50 sequences per FMU (300 in all); ``bench/robustness.py`` runs the
10,000-sequence campaign. The defects the fuzzer found are pinned below as explicit sequences.
"""
from __future__ import annotations

import math

import pytest
from hypothesis import HealthCheck, Phase, given, settings

from conftest import FMU_NAMES
from fuzzlib import Outcome, Worker, model_meta, sequences

EXAMPLES = 50
INIT = [["setup", False, 0.0, 0.0, False, 0.0], ["enter"], ["exit"]]


@pytest.fixture(scope="module")
def worker():
    w = Worker(timeout=120.0)
    yield w
    w.close()


@pytest.fixture(scope="module")
def metas(fmus):
    return {name: model_meta(path) for name, path in fmus.items()}


def check(outcome: Outcome) -> None:
    assert outcome.kind == "ok", outcome.report()


@pytest.mark.parametrize("name", FMU_NAMES)
def test_random_call_sequences_only_return_statuses(name, metas, worker):
    meta = metas[name]

    @settings(max_examples=EXAMPLES, deadline=None, database=None, derandomize=True,
              suppress_health_check=list(HealthCheck), phases=[Phase.generate, Phase.shrink])
    @given(sequences(meta))
    def run(ops):
        check(worker.run(meta, ops))

    run()


def test_harness_catches_crash_and_hang_and_restarts(metas):
    """The worker dies (SIGSEGV) or stops answering: reported with the sequence, and the next sequence runs in a
    fresh worker."""
    meta = metas["PID"]
    w = Worker(timeout=120.0)
    try:
        crash = w.run(meta, INIT + [["_crash"]])
        assert crash.kind == "crash" and "exit status -11" in crash.detail[0] and crash.ops[-1] == ["_crash"]
        assert w.run(meta, INIT).kind == "ok"  # restarted, FMU loaded: now a short timeout is fair
        w.timeout = 3.0
        hang = w.run(meta, INIT + [["_hang"]])
        assert hang.kind == "hang" and "no answer within 3 s" in hang.detail[0]
        w.timeout = 120.0
        assert w.run(meta, INIT + [["step", None, 1e-5, True]]).kind == "ok"
        assert w.restarts == 2
    finally:
        w.close()


def _vr(meta, causality, k=0):
    return meta.vrs[causality][k]


# --- defects found by the fuzzer, fixed in ehsm_fmi/fmi2.py ------------------------------------------------------
@pytest.mark.parametrize("op", [["geti", [0]], ["getb", [99999]], ["gets", [2 ** 31]], ["seti", [0], [7]],
                                ["setb", [99999], [1]], ["sets", [0], ["x"]]])
def test_integer_boolean_string_access_is_not_fatal(metas, worker, op):
    """Was fmi2Fatal: pythonfmu's typed accessors raise for a value reference of another type or an unknown one.
    Now an Error message and neutral values; the instance stays usable."""
    meta = metas["HPS"]
    o = worker.run(meta, INIT + [op, ["step", None, 1e-5, True]])
    check(o)
    assert o.statuses[-1] == 0


@pytest.mark.parametrize("how", ["garbage", "truncate", "empty", "wrongtype", "flip"])
def test_damaged_serialized_state_is_refused_not_fatal(metas, worker, how):
    """Was fmi2Fatal (json.loads raised inside pythonfmu). Now deserialising gives a state marked invalid; setting
    it logs an Error and refuses doStep (Discard) until a valid state is set, which clears it."""
    meta = metas["EHSV"]
    ops = INIT + [["getstate"], ["serialize", 0], ["deserialize", 0, how, 3], ["setstate", 1],
                  ["step", None, 1e-5, True], ["setstate", 0], ["step", None, 1e-5, True]]
    o = worker.run(meta, ops)
    check(o)
    if how != "flip":  # a flipped byte may still be a valid JSON state
        assert o.statuses[-3] == 2, o.statuses
    assert o.statuses[-1] == 0


@pytest.mark.parametrize("how", ["nan", "inf", "huge", "string"])
def test_state_with_bad_numbers_is_refused_and_nothing_changes(metas, worker, how):
    """Was "NaN after OK": a deserialized state holding NaN or inf was restored and read back. Now refused as a
    whole (the instance keeps its state), doStep refused until a valid state is set."""
    meta = metas["BentAxisMotor"]
    out = meta.vrs["output"]
    ops = INIT + [["step", None, 1e-5, True], ["getstate"], ["serialize", 0], ["deserialize", 0, how, 5],
                  ["setstate", 1], ["get", out], ["step", None, 1e-5, True], ["setstate", 0],
                  ["step", None, 1e-5, True]]
    o = worker.run(meta, ops)
    check(o)
    assert o.statuses[-3] in ((0, 2) if how == "huge" else (2,)), o.statuses  # 1e308 is finite: may step or not
    assert o.statuses[-1] == 0


def test_reinitialisation_after_initialisation_is_ignored(metas, worker):
    """exitInitializationMode a second time used to re-create the subsystem (state back to its start, silently).
    Now refused with an Error message; setupExperiment / enterInitializationMode likewise."""
    meta = metas["HPS"]
    o = worker.run(meta, INIT + [["step", None, 1e-5, True]] * 5 + [["setup", False, 0.0, 0.0, False, 0.0],
                                                                  ["enter"], ["exit"], ["get", meta.vrs["local"]]])
    check(o)


def test_unknown_value_reference_reads_zero_not_nan(metas, worker):
    """fmi2GetReal of an unknown value reference returned NaN with status OK; now 0.0 and an Error message."""
    o = worker.run(metas["PID"], INIT + [["get", [99999, 0]]])
    check(o)


def test_extreme_finite_inputs_never_give_non_finite_outputs(metas, worker):
    """Every input and tunable parameter at the ends of its range and at +-1e308, stepped: outputs finite or
    the step refused."""
    for meta in metas.values():
        for value in (1e308, -1e308, 5e-324):
            ops = INIT + [["set", meta.vrs["input"] + meta.vrs["parameter"],
                           [value] * (len(meta.vrs["input"]) + len(meta.vrs["parameter"]))]]
            ops += [["step", None, 1e-5, True]] * 3 + [["get", meta.all_vrs]]
            check(worker.run(meta, ops))
        hi = [meta.hi[v] if math.isfinite(meta.hi[v]) else 1e30 for v in meta.vrs["input"]]
        check(worker.run(meta, INIT + [["set", meta.vrs["input"], hi]] + [["step", None, 1e-5, True]] * 20))
