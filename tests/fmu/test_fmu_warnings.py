"""Warnings an FMU logs during a run that completes reach the user: counted in the manifest, summarised by
``ehsm run`` and kept whole in fmu_warnings.txt."""
from __future__ import annotations

import json
import textwrap

from ehsm.commands.cli import main


def test_fmu_warnings_are_counted_summarised_and_kept(toy_fmu, tmp_path, capsys):
    # The toy's fixed line delay T_line = 1e-5 s fits neither schedule at a 3e-5 s step: its FMU logs a warning
    # (ehsm_fmi.core), the run completes.
    path = tmp_path / "toy.toml"
    path.write_text(textwrap.dedent(f"""
        [experiment]
        stop = 3e-4
        step = 3e-5
        [components.toy]
        fmu = "{toy_fmu}"
        parameters = {{ q_in = 1e-6 }}
        """))
    out = tmp_path / "out"
    assert main(["run", str(path), "--out", str(out)]) == 0
    err = capsys.readouterr().err
    assert f"1 FMU warning(s) logged (toy: 1); all in {out / 'fmu_warnings.txt'}" in err, err
    log = (out / "fmu_warnings.txt").read_text()
    assert log.startswith("toy: [WARNING]") and "fits neither T_line = H (Jacobi)" in log
    assert json.loads((out / "manifest.json").read_text())["fmu_warnings"] == {"toy": 1}


def test_a_run_without_warnings_says_nothing_of_them(toy_fmu, tmp_path, capsys):
    path = tmp_path / "toy.toml"
    path.write_text(textwrap.dedent(f"""
        [experiment]
        stop = 1e-4
        step = 1e-5
        [components.toy]
        fmu = "{toy_fmu}"
        """))
    assert main(["run", str(path), "--out", str(tmp_path / "out")]) == 0
    assert "FMU warning" not in capsys.readouterr().err
    assert (tmp_path / "out" / "fmu_warnings.txt").read_text() == ""
