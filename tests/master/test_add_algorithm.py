"""Adding an algorithm touches one place (docs/architecture.md): a trivial one, declared in this file and
registered, is validated, run on the mock slaves (ehsm.slaves.mock) and checked against the analytic first steps."""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import pytest

from ehsm.execution import algorithms
from ehsm.execution.algorithms import Algorithm, Options
from ehsm.errors import ScenarioError
from ehsm.execution.loop import Execution
from ehsm.observers import Recorder
from ehsm.scenario.system import load_system

from master_helpers import oscillator


@dataclass(frozen=True)
class SequentialOptions(Options):
    first: str | None = None
    """The component that steps first; the others follow in scenario order (default: the first one)."""

    def validate(self, experiment, components):
        if self.first is not None and self.first not in components:
            return [("experiment.options.first", f"'{self.first}' is not a component; expected one of "
                                                 f"{sorted(components)}")]
        return []


class Sequential(Algorithm):
    """Gauss-Seidel in scenario order, rotated to start at ``first``: each slave steps on the outputs its
    predecessors published at the end of the step."""

    name = "sequential"
    Options = SequentialOptions

    @classmethod
    def round_trip_steps(cls, options):
        return 1

    def setup(self, exchange, slaves, timebase, plan):
        super().setup(exchange, slaves, timebase, plan)
        k = exchange.names.index(self.options.first) if self.options.first else 0
        self.sequence = [(k + j) % len(slaves) for j in range(len(slaves))]

    def do_step(self, tick, limit):
        t, h = self.tb.time(tick), self.tb.dt
        for i in self.sequence:
            self.exchange.push(i, t)
            self.slaves[i].do_step(t, h)
            self.exchange.pull(i)
        self.stats["steps"] += 1
        return 1


@pytest.fixture
def sequential(monkeypatch):
    monkeypatch.setattr(algorithms, "REGISTRY", dict(algorithms.REGISTRY))
    return algorithms.register(Sequential)


def _run(path, overrides=None):
    system = load_system(path, overrides)
    rec = Recorder(system.recording.variables, 1)
    result = Execution(system, [rec]).run()
    assert result.status == "completed", result.message
    return rec


def test_a_registered_algorithm_runs_with_its_typed_options(scenario, sequential):
    """One step of H from x = (1, 0). a first: a holds b.y(0) = 0, so a.y(H) = 1, and b integrates a.y(H) = 1:
    b.y(H) = -H. b first: b integrates a.y(0) = 1, b.y(H) = -H, then a integrates b.y(H): a.y(H) = 1 - H^2.
    Exact to rounding."""
    H = 0.1
    path = scenario(oscillator("sequential", H, stop=H))
    a_first = _run(path)
    assert a_first.column("a.y")[1] == pytest.approx(1.0, abs=1e-14)
    assert a_first.column("b.y")[1] == pytest.approx(-H, abs=1e-14)
    b_first = _run(path, {"experiment.options.first": "b"})
    assert b_first.column("a.y")[1] == pytest.approx(1 - H ** 2, abs=1e-14)
    assert b_first.column("b.y")[1] == pytest.approx(-H, abs=1e-14)


def test_a_registered_algorithm_validates_its_options(scenario, sequential):
    path = scenario(oscillator("sequential", 0.1))
    with pytest.raises(ScenarioError) as e:
        load_system(path, {"experiment.options.first": "c"})
    assert any(p.key == "experiment.options.first" and "'c' is not a component" in p.message for p in e.value.problems)
    with pytest.raises(ScenarioError) as e:
        load_system(path, {"experiment.options.firts": "a"})
    assert any(p.key == "experiment.options.firts" and "expected one of: first" in p.message for p in e.value.problems)
    with pytest.raises(ScenarioError) as e:
        load_system(path, {"experiment.options.first": 3})
    assert any(p.key == "experiment.options.first" and "expected a string" in p.message for p in e.value.problems)


def test_validation_asks_the_class_what_it_is(scenario, sequential):
    """Step multiples and algebraic loops are refused from the class's declarations, naming the algorithms
    that can (so the new one appears in the messages without being listed anywhere else)."""
    text = oscillator("sequential", 0.1).replace('[components.b]', '[components.b]\n    step_multiple = 2')
    with pytest.raises(ScenarioError) as e:
        load_system(scenario(text))
    assert any("supported by 'jacobi' and 'gauss-seidel', not by 'sequential'" in p.message for p in e.value.problems)
    with pytest.raises(ScenarioError) as e:
        load_system(scenario(oscillator("sequentail", 0.1)))
    assert any("unknown algorithm 'sequentail'" in p.message and "sequential" in p.message for p in e.value.problems)


def test_register_refuses_an_incomplete_algorithm(sequential):
    class NoStep(Algorithm):
        name = "no-step"

    with pytest.raises(TypeError, match="does not implement do_step"):
        algorithms.register(NoStep)

    class Taken(Sequential):
        pass

    with pytest.raises(ValueError, match="'sequential' is taken"):
        algorithms.register(Taken)


@pytest.mark.parametrize("name", sorted(algorithms.REGISTRY))
def test_every_builtin_algorithm_declares_typed_options_and_documents_them(name):
    """Every option a scenario may give has a type the reader checks and a default, and is named in the scenario
    format's documentation (scenarios/README.md) with its algorithm."""
    cls = algorithms.REGISTRY[name]
    types = cls.Options.types()
    assert set(types.values()) <= {int, float, str, list, bool}
    assert cls.Options.from_dict({}) == cls.Options()
    readme = (Path(__file__).resolve().parents[2] / "scenarios" / "README.md").read_text()
    entry = readme.split(f"- `{name}`", 1)
    assert len(entry) == 2, f"scenarios/README.md has no entry '- `{name}`'"
    text = entry[1].split("\n- `", 1)[0]
    assert [k for k in types if f"`{k}`" not in text] == [], f"options of '{name}' missing from its README entry"
