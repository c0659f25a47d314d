"""The master on real FMUs it did not build: tiny pythonfmu FMUs made here, independently of ehsm_fmi."""
from __future__ import annotations

import json

import numpy as np
import pytest

from ehsm.runner import run_scenario
from ehsm.slaves.slave import extract_cached, read_model_info

from master_helpers import oscillator
from master_fmu_factory import build


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    d = tmp_path_factory.mktemp("fmus")
    return {"int1": build("integrator", d, x0=1.0), "int0": build("integrator", d, x0=0.0),
            "gain1": build("gain", d), "gain2": build("gain", d), "fail": build("failing", d)}


def fmu_oscillator(fmus, algorithm: str, recorded: str) -> str:
    """Two integrator FMUs coupled into x1' = x2, x2' = -x1 (x1(0) = 1), 1 s at 0.01 s, recording ``recorded``."""
    return f"""
    connections = ["a.x -> b.u", "b.x -> a.u"]
    [experiment]
    stop = 1.0
    step = 0.01
    algorithm = "{algorithm}"
    [components.a]
    fmu = "{fmus['int1']}"
    [components.b]
    fmu = "{fmus['int0']}"
    parameters = {{ k = -1.0 }}
    [recording]
    variables = {recorded}
    """


@pytest.fixture(autouse=True)
def cache(tmp_path_factory, monkeypatch):
    monkeypatch.setenv("EHSM_CACHE_DIR", str(tmp_path_factory.getbasetemp() / "fmu-cache"))


def test_model_info_from_an_independent_fmu(fmus):
    info = read_model_info(fmus["int1"])
    assert info.feedthrough("x") == () and info.variables["steps"].type == "Integer"
    assert read_model_info(fmus["gain1"]).feedthrough("y") == ("u",)  # no dependencies attribute: all inputs
    assert info.can_get_set_state and len(info.sha256) == 64


def test_extraction_is_cached_by_sha256(fmus):
    a = extract_cached(fmus["int1"])
    (a / "marker").write_text("kept")
    b = extract_cached(fmus["int1"])
    assert a == b and (b / "marker").read_text() == "kept" and a.name == read_model_info(fmus["int1"]).sha256


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_fmu_oscillator_matches_the_mock_run(fmus, scenario, tmp_path, algorithm):
    """Two integrator FMUs (x += k u dt, exact for a held input) coupled as the mock oscillator: the
    co-simulations must agree to rounding (1e-12) with the mocks, which integrate exactly too, and the
    Integer output 'steps' counts the steps."""
    text = fmu_oscillator(fmus, algorithm, '["a.x", "b.x", "a.steps"]') + '    formats = ["csv", "mat"]\n'
    res = run_scenario(scenario(text), tmp_path / "fmu")
    mock = run_scenario(scenario(oscillator(algorithm, 0.01), "mock.toml"), tmp_path / "mock")
    assert res.status == "completed"
    assert np.allclose(res["a.x"], mock["a.y"], atol=1e-12)
    assert np.allclose(res["b.x"], mock["b.y"], atol=1e-12)
    assert res["a.steps"][-1] == 100
    manifest = json.loads((tmp_path / "fmu" / "manifest.json").read_text())
    assert manifest["components"]["a"]["sha256"] == read_model_info(fmus["int1"]).sha256
    assert manifest["components"]["a"]["guid"] == read_model_info(fmus["int1"]).guid
    from scipy.io import loadmat
    mat = loadmat(tmp_path / "fmu" / "results.mat")
    assert np.allclose(mat["a_x"].ravel(), res["a.x"])


def test_iterative_with_fmu_rollback(fmus, scenario, tmp_path):
    """Two gain FMUs in an algebraic loop (y1 = 0.8 u1 + 1, y2 = 0.5 u2 + 2): rolled back through
    fmi2Get/SetFMUstate until y1 = (0.8 * 2 + 1) / (1 - 0.4) within the loop tolerance (1e-8 relative)."""
    text = f"""
    connections = ["g1.y -> g2.u", "g2.y -> g1.u"]
    [experiment]
    stop = 0.5
    step = 0.1
    algorithm = "iterative"
    options = {{ rtol = 1e-10, atol = 1e-12, max_iterations = 80 }}
    [components.g1]
    fmu = "{fmus['gain1']}"
    parameters = {{ a = 0.8, b = 1.0 }}
    [components.g2]
    fmu = "{fmus['gain2']}"
    parameters = {{ a = 0.5, b = 2.0 }}
    """
    res = run_scenario(scenario(text), tmp_path / "it")
    assert res.status == "completed", res.message
    assert np.allclose(res["g1.y"][1:], (0.8 * 2 + 1) / 0.6, rtol=1e-8)
    assert res.quality["counters"]["rollbacks"] > 0


def test_fmu_failure_mid_run(fmus, scenario, tmp_path):
    """An FMU that returns fmi2Discard at t = 0.5: results up to 0.5, the FMU's own log message in the
    error report, exit status 1."""
    text = f"""
    [experiment]
    stop = 1.0
    step = 0.1
    [components.f]
    fmu = "{fmus['fail']}"
    """
    res = run_scenario(scenario(text), tmp_path / "f")
    assert res.status == "failed" and res.exit_code == 1 and res.out_dir == tmp_path / "f.failed"
    err = json.loads((res.out_dir / "error.json").read_text())["error"]
    assert err["component"] == "f" and err["function"] == "fmi2DoStep" and err["status"] == "Discard"
    assert err["time"] == pytest.approx(0.5) and any("cannot go on at t = 0.500" in m for m in err["log"])
    t = np.loadtxt(res.out_dir / "results.csv", delimiter=",", skiprows=1)[:, 0]
    assert t[-1] == pytest.approx(0.5)


@pytest.mark.parametrize("algorithm", ["jacobi", "gauss-seidel"])
def test_fmu_calls_in_a_compiled_batch_match_the_python_calls(fmus, scenario, monkeypatch, algorithm):
    """The integrator oscillator with nothing but Real exchanged: its FMI calls made by a compiled call batch
    (ehsm/execution/call_batch.py) give the Python path's values bit for bit, and the benchmarks' call timer counts the
    same calls per FMU on both paths."""
    import ehsm.execution.call_batch as call_batch
    from ehsm.execution.loop import Execution
    from ehsm.observers import Recorder
    from ehsm.slaves.slave import timed_calls
    from ehsm.scenario.system import load_system

    system = load_system(scenario(fmu_oscillator(fmus, algorithm, '["a.x", "b.x"]')))
    got = []
    for batched in (True, False):
        with monkeypatch.context() as m:
            if not batched:
                m.setattr(call_batch, "unbatchable", lambda *a: "switched off by the test")
            rec = Recorder(system.recording.variables)
            with timed_calls() as timer:
                ex = Execution(system, [rec])
                assert ex.run().status == "completed"
            got.append((ex.settings()["calls"], rec.data.copy(), {k: v[1] for k, v in timer.by_slave.items()}))
    (calls_b, data_b, counts_b), (calls_p, data_p, counts_p) = got
    assert calls_b == "compiled batch per step" and calls_p.startswith("python per call")
    assert np.array_equal(data_b, data_p)
    assert counts_b == counts_p and counts_b["a"] > 300
    assert data_b[-1, 1] == pytest.approx(np.cos(1.0), abs=0.01)


def test_an_integer_output_keeps_the_fmu_calls_in_python(fmus, scenario):
    from ehsm.execution.loop import Execution
    from ehsm.scenario.system import load_system

    ex = Execution(load_system(scenario(f"""
    [experiment]
    stop = 0.1
    step = 0.01
    [components.a]
    fmu = "{fmus['int1']}"
    [recording]
    variables = ["a.x", "a.steps"]
    """)))
    assert ex.run().status == "completed"
    assert ex.settings()["calls"] == "python per call: 'a' exchanges Integer or Boolean values"
