"""The unit-string parser against hand-derived SI definitions, and the build command's failure reporting."""
from __future__ import annotations

import math
import shutil

import pytest

from ehsm_fmi.units import BASE, UnitError, parse_unit
from fmu_testing import FMU_SUBSYSTEMS, subsystem_class


def _exp(**kw):
    return tuple(kw.get(b, 0) for b in BASE)


@pytest.mark.parametrize("text, factor, exps", [
    ("1", 1.0, _exp()),
    ("m3/s", 1.0, _exp(m=3, s=-1)),
    ("Pa.s/m3", 1.0, _exp(kg=1, m=-4, s=-1)),
    ("N.m/A", 1.0, _exp(kg=1, m=2, s=-2, A=-1)),
    ("kg.m2", 1.0, _exp(kg=1, m=2)),
    ("N.m.s/rad", 1.0, _exp(kg=1, m=2, s=-1, rad=-1)),
    ("m3/(s.Pa)", 1.0, _exp(kg=-1, m=4, s=1)),
    ("rad/s", 1.0, _exp(s=-1, rad=1)),
    ("A/rad", 1.0, _exp(A=1, rad=-1)),
    ("mA", 1e-3, _exp(A=1)),
    ("mA/(rad.s)", 1e-3, _exp(A=1, rad=-1, s=-1)),
    ("mA.s/rad", 1e-3, _exp(A=1, s=1, rad=-1)),
    ("rev/min", 2 * math.pi / 60, _exp(rad=1, s=-1)),
    ("mm2", 1e-6, _exp(m=2)),
    ("bar", 1e5, _exp(kg=1, m=-1, s=-2)),
    ("1/s", 1.0, _exp(s=-1)),
    ("kg/m3", 1.0, _exp(kg=1, m=-3)),
    ("m2/s", 1.0, _exp(m=2, s=-1)),
    ("L/min", 1e-3 / 60, _exp(m=3, s=-1)),
])
def test_parse_unit(text, factor, exps):
    unit = parse_unit(text)
    assert unit.exponents == exps
    assert unit.factor == pytest.approx(factor, rel=1e-15)  # products of exact decimal factors: one rounding each


@pytest.mark.parametrize("text", ["", "m s", "m3/s/Pa", "(m)/s", "m3/(s.Pa", "furlong", "m0", "m/", "Nm"])
def test_parse_unit_rejects(text):
    with pytest.raises(UnitError):
        parse_unit(text)


@pytest.mark.parametrize("name", list(FMU_SUBSYSTEMS))
def test_every_unit_of_the_physics_parses(name):
    cls = subsystem_class(name)
    units = {p.unit for p in cls.parameters} | {v.unit for v in (*cls.inputs, *cls.outputs, *cls.states)}
    for unit in units - {""}:   # "": no unit of its own (the signal source's values: the unit of the input driven)
        parse_unit(unit)


def test_build_fails_loudly_naming_the_fmu(tmp_path):
    from ehsm_build.build import FMU_SRC, BuildError, build_all

    src = tmp_path / "src"
    src.mkdir()
    shutil.copy(FMU_SRC / "PID.py", src / "PID.py")
    (src / "Broken.py").write_text("import ehsm_fmi\n\nclass Broken(ehsm_fmi.SubsystemSlave):\n    pass\n")
    with pytest.raises(BuildError) as exc:
        build_all(tmp_path / "out", ["PID", "Broken", "Missing"], smoke=False, src=src)
    text = str(exc.value)
    assert "Broken: build failed" in text and "Missing: build failed" in text and "PID" not in text


def test_build_command_builds_validates_and_smoke_runs(tmp_path):
    from ehsm.commands.cli import main

    assert main(["build", "--out", str(tmp_path), "--only", "PID", "--only", "Throttle"]) == 0
    assert sorted(p.name for p in tmp_path.glob("*.fmu")) == ["PID.fmu", "Throttle.fmu"]


def test_build_fills_the_kernel_cache_and_says_so(tmp_path, monkeypatch, capsys):
    """The smoke run compiles into the cache; a second build finds every kernel there and says so."""
    from ehsm.commands.cli import main

    monkeypatch.setenv("EHSM_CACHE_DIR", str(tmp_path / "cache"))
    args = ["build", "--out", str(tmp_path / "out"), "--only", "PID", "--only", "Throttle"]
    assert main(args) == 0
    first = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("kernel cache: ")]
    assert len(first) == 1 and "compiled" in first[0] and str(tmp_path / "cache" / "numba") in first[0], first
    assert main(args) == 0
    second = [ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("kernel cache: ")]
    assert len(second) == 1 and "already in" in second[0] and "nothing compiled" in second[0], second
