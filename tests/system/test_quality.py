"""Coupling-quality verdicts: the line's stored energy is separated from the coupling error, and the verdict flips
from ok to warn when the coupling is made deliberately coarse."""
from __future__ import annotations

import json
import re

from conftest import SCENARIOS, fmu_overrides
from ehsm.cli import main


STOP = 0.1


def _quality(fmus, tmp_path, capsys, step: float) -> tuple[dict, str]:
    out = tmp_path / f"H{step:g}"
    args = ["run", str(SCENARIOS / "default.toml"), "--out", str(out), "--step", repr(step),
            "--set", f"experiment.stop={STOP!r}"]
    for k, v in fmu_overrides(SCENARIOS / "default.toml", fmus).items():
        args += ["--set", f'{k}="{v}"']
    assert main(args) == 0
    return json.loads((out / "quality.json").read_text()), capsys.readouterr().out


def _check_guide_quotes(q: dict, step: float) -> None:
    """scenarios/README.md quotes the largest relative_abs_coupling_residual of these runs (to its last digit)."""
    row = re.search(r"the first ([\d.]+) s of the default scenario, largest bond: ([\d.]+) % at 1e-5 s, "
                    r"([\d.]+) % at 1e-4 s", (SCENARIOS / "README.md").read_text())
    assert row and float(row[1]) == STOP, "scenarios/README.md: the quality threshold row's figures not found"
    quoted = row[2] if step == 1e-5 else row[3]
    value = 100 * max(b["relative_abs_coupling_residual"] for b in q["bonds"])
    half_unit = 0.5 * 10.0 ** -len(quoted.partition(".")[2])
    assert abs(value - float(quoted)) <= half_unit, f"scenarios/README.md quotes {quoted} % at H = {step:g} s: " \
                                                   f"the run gives {value:.4g} %"


def test_stored_energy_is_not_counted_as_coupling_error(fmus, tmp_path, capsys):
    q, printed = _quality(fmus, tmp_path, capsys, 1e-5)
    line_b = next(b for b in q["bonds"] if b["name"] == "axis 1 line B")
    # the raw residual E_a - E_b is mostly the energy of compression the line's oil gained (p^2 V / 2B, > 0.05 J
    # charging from rest to about 65 bar in 5 cm3 at 1.5 GPa: 0.07 J)
    assert 0.05 < line_b["stored_energy_change_J"] < 0.1
    assert abs(line_b["energy_residual_J"] - line_b["stored_energy_change_J"]) < 1e-3 * abs(line_b["energy_residual_J"])
    assert line_b["relative_energy_residual"] > 0.01 and line_b["relative_coupling_residual"] < 1e-4
    assert q["verdict"] == "ok" and all(b["verdict"] == "ok" for b in q["bonds"])
    assert "coupling quality: ok (4 bond(s)" in printed
    assert {th["figure"] for th in q["thresholds"]} == {"relative_abs_coupling_residual", "relative_coupling_residual"}
    _check_guide_quotes(q, 1e-5)


def test_a_coarse_coupling_is_flagged(fmus, tmp_path, capsys):
    q, printed = _quality(fmus, tmp_path, capsys, 1e-4)
    assert q["verdict"] == "warn", q["bonds"]
    warned = [b for b in q["bonds"] if b["verdict"] == "warn"]
    assert warned and all("relative_abs_coupling_residual" in b["verdict_reasons"][0] for b in warned)
    assert "coupling quality: warn" in printed
    _check_guide_quotes(q, 1e-4)
