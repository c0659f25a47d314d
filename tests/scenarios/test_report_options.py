"""``ehsm report``: ``--list`` says what every job runs, ``--out`` takes the runs with it (``DIR/runs``, unless
``--work``), a partial report (``--only``) holds only the sections whose runs were made and none of the full
report's staleness text, and the servo valve's rated flow at 70 bar is a simulated point at steady state."""
from __future__ import annotations

import re
from pathlib import Path

import pytest

from ehsm.commands.cli import main
from ehsm_report.jobs import jobs
from ehsm_report.paper import FLOW_SETTLED, SCEN


def test_list_names_every_job_with_its_scenario_or_reference_and_purpose(capsys):
    assert main(["report", "--list"]) == 0
    lines = capsys.readouterr().out.splitlines()
    J = jobs(Path("w"))
    assert [line.split()[0] for line in lines] == [j["key"] for j in J]
    for line, j in zip(lines, J):
        key, source, what = re.split(r"\s{2,}", line, maxsplit=2)
        assert source == (f"scenarios/{Path(j['scenario']).name}" if j["kind"] == "cosim" else
                          f"reference, rtol {j.get('rtol', 1e-8):g}"), line
        assert len(what) > 10, line
    assert main(["report", "--list", "--only", "fig06*"]) == 0
    assert [line.split()[0] for line in capsys.readouterr().out.splitlines()] == [
        "fig06", "fig06_flow200bar", "fig06_flow70bar"]


@pytest.fixture(scope="module")
def partial(fmus, tmp_path_factory):
    """``ehsm report --only 'fig06*' --out DIR`` (no --work) on the freshly built FMUs."""
    out = tmp_path_factory.mktemp("report") / "doc"
    code = main(["report", "--only", "fig06*", "--jobs", "1", "--out", str(out), "--fmu-dir",
                 str(Path(fmus["EHSV"]).parent)])
    return code, out


def test_out_takes_the_runs_with_it(partial):
    code, out = partial
    assert code == 0
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["fig06", "fig06_flow200bar", "fig06_flow70bar"]
    assert (out / "runs" / "fig06" / "results.csv").is_file() and (out / "validation.md").is_file()


def test_a_partial_report_holds_only_its_sections(partial):
    text = (partial[1] / "validation.md").read_text()
    assert re.findall(r"^## (.*?):", text, re.M) == ["Fig. 6"]
    assert "a partial report" in text.splitlines()[0]
    for boilerplate in ("Not available", "not available", "do not edit by hand", "checked by the test",
                        "Source digest", "test_validation_doc"):
        assert boilerplate not in text, boilerplate


def test_the_rated_flow_at_70_bar_is_a_settled_simulated_point(partial, fmus):
    """docs/validation.md's rated flow: the flow of the valve at 70 bar valve drop (P 70 bar, A and B 35 bar, T 0),
    read once settled; the same run twice as long gives the same figure."""
    import ehsm

    text = (partial[1] / "validation.md").read_text()
    (q, drift), = re.findall(r"\| no-load flow at 70 bar valve drop, settled \| [^|]* \| ([0-9.]+) L/min "
                             r"\(drift ([-+0-9.e]+)\) \|", text)
    assert abs(float(drift)) < FLOW_SETTLED
    longer = ehsm.simulate(SCEN / "fig06_ehsv.toml", stop=0.3, record=["valve.A_q"],
                           fmu_dir=Path(fmus["EHSV"]).parent,
                           overrides={"components.valve.ports.P.pressure": 70e5,
                                      "components.valve.ports.A.pressure": 35e5,
                                      "components.valve.ports.B.pressure": 35e5})
    assert f"{longer['valve.A_q'][-1] * 6e4:.2f}" == q


def test_fmus_built_from_other_physics_are_refused_before_anything_runs(fmus, tmp_path, capsys):
    # A worker that runs a reference job after a co-simulation imports the physics its FMU brought: FMUs built from
    # other ehsm_physics sources would mix two versions in one document, so the report refuses them (exit 2), naming
    # the FMU and the first file that differs. The fresh FMUs pass the same check.
    import shutil
    import zipfile

    from ehsm_report.report import stale_fmus

    folder = tmp_path / "fmus"
    folder.mkdir()
    for path in fmus.values():
        shutil.copy(path, folder)
    J = [j for j in jobs(tmp_path / "w", folder) if j["key"] == "fig06"]
    assert stale_fmus(J, folder) == []
    ehsv = folder / "EHSV.fmu"
    old = tmp_path / "old.fmu"
    with zipfile.ZipFile(ehsv) as src, zipfile.ZipFile(old, "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            if item.filename == "resources/ehsm_physics/servo_valve.py":
                data += b"\n# an older version\n"
            dst.writestr(item, data)
    old.replace(ehsv)
    assert stale_fmus(J, folder) == ["EHSV.fmu (ehsm_physics/servo_valve.py)"]
    code = main(["report", "--only", "fig06", "--out", str(tmp_path / "doc"), "--fmu-dir", str(folder)])
    err = capsys.readouterr().err
    assert code == 2 and "EHSV.fmu (ehsm_physics/servo_valve.py) differ" in err and "ehsm build" in err
    assert not (tmp_path / "doc").exists()
