"""The session's shared FMU builds (tests/shared_fmus.py): two processes asking for the same FMUs at once build
each of them once, between them, and both read the same complete files."""
from __future__ import annotations

import json
import subprocess
import sys
import zipfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ASK = """
import json, sys
sys.path.insert(0, {here!r})
from shared_fmus import catalogue_fmus
paths, built = catalogue_fmus({root!r}, ["PID", "Throttle", "SignalSource"])
print(json.dumps({{"paths": {{n: str(p) for n, p in paths.items()}}, "built": built}}))
"""


def test_two_processes_build_each_fmu_once_and_read_the_same_files(tmp_path):
    code = ASK.format(here=str(HERE), root=str(tmp_path / "shared"))
    procs = [subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
             for _ in range(2)]
    answers = []
    for proc in procs:
        out, err = proc.communicate(timeout=600)
        assert proc.returncode == 0, err[-3000:]
        answers.append(json.loads(out.strip().splitlines()[-1]))
    assert sorted(answers[0]["built"] + answers[1]["built"]) == ["PID", "SignalSource", "Throttle"], answers
    assert answers[0]["paths"] == answers[1]["paths"]
    folder = Path(answers[0]["paths"]["PID"]).parent
    assert sorted(p.name for p in folder.iterdir()) == ["PID.fmu", "SignalSource.fmu", "Throttle.fmu"]
    for path in answers[0]["paths"].values():
        with zipfile.ZipFile(path) as z:
            assert z.testzip() is None and "modelDescription.xml" in z.namelist()
