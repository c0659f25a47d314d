"""A run of an SSP package checkpoints and resumes like a scenario file (issue 20): the checkpoint's identity is
the package (SHA-256) and the FMUs it holds, the resumed run's results are the uninterrupted run's, bit for bit."""
from __future__ import annotations

from ehsm.commands.cli import main
from ehsm.execution.checkpoint import Schedule
from ehsm.runner import run_scenario
from ssp_hand_written import hand_written_package


def test_package_resume_bit_identical(ssp_fmus, tmp_path, capsys):
    package = hand_written_package(tmp_path / "hand.ssp", ssp_fmus)
    whole = run_scenario(package, tmp_path / "whole", checkpoints=Schedule(at=(0.0025,)))
    assert whole.status == "completed"
    ckpt = whole.files["checkpoint0"]
    assert main(["run", "--resume", str(ckpt), "--out", str(tmp_path / "resumed")]) == 0
    for f in ("results.csv", "quality.json", "fmu_warnings.txt"):
        assert (whole.out_dir / f).read_bytes() == (tmp_path / "resumed" / f).read_bytes(), f
    other = hand_written_package(tmp_path / "other.ssp", ssp_fmus, ssd_edit=lambda s: s.replace("0.005", "0.006"))
    capsys.readouterr()
    assert main(["run", str(other), "--resume", str(ckpt), "--out", str(tmp_path / "refused")]) == 2
    assert "another scenario" in capsys.readouterr().err
