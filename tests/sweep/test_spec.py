"""The [sweep] section: expansion into variants, stable run ids, seeded sampling, and clear errors."""
from __future__ import annotations

import numpy as np
import pytest

from ehsm.commands.cli import main
from ehsm.errors import ScenarioError
from ehsm.sweep import load_sweep, run_sweep
from sweep_helpers import lag

GRID = """
[sweep]
[[sweep.factors]]
input = "lag.u"
field = "after"
name = "u"
values = [0.5, 1.0, 2.0]
[[sweep.factors]]
key = "components.lag.parameters.bias_y"
range = [-1.0, 1.0]
num = 3
"""


def test_grid_is_the_cartesian_product_with_stable_ids(scenario):
    spec = load_sweep(scenario(lag(GRID)))
    assert [f.name for f in spec.factors] == ["u", "components.lag.parameters.bias_y"]
    got = [(v.values["u"], v.values["components.lag.parameters.bias_y"]) for v in spec.variants]
    assert got == [(u, b) for u in (0.5, 1.0, 2.0) for b in (-1.0, 0.0, 1.0)]
    assert len({v.run_id for v in spec.variants}) == 9
    again = load_sweep(scenario(lag(GRID), name="copy.toml"))
    assert [v.run_id for v in again.variants] == [v.run_id for v in spec.variants]
    v = spec.variants[5]
    assert v.overrides["components.lag.parameters.bias_y"] == 1.0
    step = [e for e in v.overrides["inputs"] if e["to"] == "lag.u"][0]
    assert step["after"] == 1.0 and step["time"] == 0.05 and step["signal"] == "step"


def _sampled(method: str, seed: int, samples: int = 10, scale: str = "linear", lo: float = 0.5, hi: float = 2.0):
    return f"""
    [sweep]
    method = "{method}"
    samples = {samples}
    seed = {seed}
    [[sweep.factors]]
    input = "lag.u"
    field = "after"
    name = "u"
    range = [{lo}, {hi}]
    scale = "{scale}"
    [[sweep.factors]]
    key = "components.lag.parameters.bias_y"
    name = "bias"
    range = [-1.0, 1.0]
    """


def _matrix(spec) -> np.ndarray:
    return np.array([[v.values[f.name] for f in spec.factors] for v in spec.variants])


@pytest.mark.parametrize("method", ["lhs", "random"])
def test_seeded_sampling_is_reproducible_and_within_bounds(scenario, method):
    a = _matrix(load_sweep(scenario(lag(_sampled(method, 7)), "a.toml")))
    b = _matrix(load_sweep(scenario(lag(_sampled(method, 7)), "b.toml")))
    c = _matrix(load_sweep(scenario(lag(_sampled(method, 8)), "c.toml")))
    assert a.shape == (10, 2)
    assert np.array_equal(a, b)  # same seed: the same samples, bit for bit
    assert not np.array_equal(a, c)
    assert np.all((a[:, 0] >= 0.5) & (a[:, 0] <= 2.0)) and np.all((a[:, 1] >= -1.0) & (a[:, 1] <= 1.0))


@pytest.mark.parametrize("scale", ["linear", "log"])
def test_latin_hypercube_puts_one_sample_in_each_stratum(scenario, scale):
    """The defining LHS property: with N samples, each of the N equal strata of every factor's range (equal in
    log for a log scale) holds exactly one sample."""
    n = 12
    m = _matrix(load_sweep(scenario(lag(_sampled("lhs", 3, n, scale, 0.1, 10.0)))))
    u0 = (np.log(m[:, 0] / 0.1) / np.log(100.0)) if scale == "log" else (m[:, 0] - 0.1) / 9.9
    u1 = (m[:, 1] + 1.0) / 2.0
    for u in (u0, u1):
        assert sorted(np.floor(u * n).astype(int)) == list(range(n))


def test_values_factors_are_crossed_with_the_samples(scenario):
    text = lag(_sampled("lhs", 1, 4) + """
    [[sweep.factors]]
    key = "experiment.algorithm"
    values = ["jacobi", "gauss-seidel"]
    """)
    spec = load_sweep(scenario(text))
    assert len(spec.variants) == 8
    assert [v.values["experiment.algorithm"] for v in spec.variants] == ["jacobi"] * 4 + ["gauss-seidel"] * 4
    assert _matrix(spec)[:4, :2].tolist() == _matrix(spec)[4:, :2].tolist()


BAD = [
    ('[sweep]\nmethod = "sobol"\n[[sweep.factors]]\nkey = "experiment.stop"\nvalues = [1.0]\n', "sweep.method"),
    ("[sweep]\n", "sweep.factors"),
    ('[sweep]\ncolour = 1\n[[sweep.factors]]\nkey = "experiment.stop"\nvalues = [1.0]\n', "sweep.colour"),
    ('[sweep]\n[[sweep.factors]]\nkey = "experiment.stop"\ninput = "lag.u"\nvalues = [1.0]\n', "sweep.factors[0]"),
    ('[sweep]\n[[sweep.factors]]\nkey = "experiment.stop"\nrange = [2.0, 1.0]\nnum = 3\n', "sweep.factors[0].range"),
    ('[sweep]\n[[sweep.factors]]\nkey = "experiment.stop"\nrange = [1.0, 2.0]\n', "sweep.factors[0].num"),
    ('[sweep]\n[[sweep.factors]]\nkey = "experiment.stop"\nvalues = [1.0, 1.0]\n', "sweep.factors[0].values"),
    ('[sweep]\n[[sweep.factors]]\ninput = "acc.u"\nvalues = [1.0]\n', "sweep.factors[0].input"),
    ('[sweep]\nmethod = "lhs"\nsamples = 4\n[[sweep.factors]]\nkey = "experiment.stop"\nrange = [1.0, 2.0]\n',
     "sweep.seed"),
    ('[sweep]\nmethod = "lhs"\nseed = 4\n[[sweep.factors]]\nkey = "experiment.stop"\nrange = [1.0, 2.0]\n',
     "sweep.samples"),
    ('[sweep]\n[[sweep.factors]]\nkey = "experiment.stop"\nvalues = [1.0]\n[[sweep.metrics]]\nname = "m"\n'
     'kind = "peak"\nvariable = "lag.y"\n', "sweep.metrics[0]"),
    ('[sweep]\n[[sweep.factors]]\nkey = "experiment.stop"\nvalues = [1.0]\n[[sweep.metrics]]\nname = "m"\n'
     'kind = "steady"\nvariable = "lag.y"\nwindow = -1.0\n', "sweep.metrics[0]"),
]


@pytest.mark.parametrize("section, key", BAD)
def test_malformed_sections_name_the_key(scenario, section, key):
    with pytest.raises(ScenarioError) as exc:
        load_sweep(scenario(lag(section)))
    assert f"[{key}]" in str(exc.value)


@pytest.mark.parametrize("section, key", [
    ('[sweep]\n[[sweep.factors]]\nkey = "components.lag.parameter.bias_y"\nvalues = [1.0]\n',
     "components.lag.parameter"),
    ('[sweep]\n[[sweep.factors]]\nkey = "experiment.stop"\nvalues = [1.0]\n[[sweep.metrics]]\nname = "m"\n'
     'kind = "steady"\nvariable = "lag.nope"\n', "sweep.metrics[0].variable"),
])
def test_sections_that_do_not_fit_the_system_are_caught_before_anything_runs(scenario, tmp_path, section, key):
    with pytest.raises(ScenarioError) as exc:
        run_sweep(scenario(lag(section)), tmp_path / "out", workers=1)
    assert key in str(exc.value)
    assert not (tmp_path / "out").exists()


def test_cli_reports_a_malformed_section_without_traceback(scenario, capsys):
    path = scenario(lag(BAD[4][0]))
    assert main(["sweep", str(path), "--workers", "1"]) == 2
    err = capsys.readouterr().err
    assert "invalid scenario" in err and "[sweep.factors[0].range]" in err and "Traceback" not in err
    assert main(["sweep", str(path.parent / "missing.toml")]) == 2
    assert "scenario file not found" in capsys.readouterr().err


def test_run_ignores_the_sweep_section(scenario, tmp_path):
    from ehsm.runner import run_scenario
    res = run_scenario(scenario(lag(GRID)), tmp_path / "single")
    assert res.status == "completed"
