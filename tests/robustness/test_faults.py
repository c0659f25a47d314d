"""Faults in a running system: a component failing at a chosen time (each failure mode of the test FMU), an FMU
that hangs (the master's call timeout), a full disk, an unwritable output folder, SIGINT. In every case the
master reports the cause, writes what it has, exits non-zero, and every file on disk is complete (atomic writes).
"""
from __future__ import annotations

import contextlib
import errno
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from ehsm.commands.cli import main
from ehsm.runner import run_scenario

FAIL_AT = 0.1
STEP = 1e-3


def faulty_scenario(tmp_path: Path, faulty: Path, pid: Path, mode: int, stop: float = 0.2,
                    extra: str = "") -> Path:
    """Faulty FMU (y = t) read by the PID FMU as the measured angle; PID's current fed back into Faulty.u."""
    text = f"""
    connections = ["faulty.y -> pid.theta", "pid.i -> faulty.u"]
    [experiment]
    stop = {stop}
    step = {STEP}
    algorithm = "jacobi"
    {extra}
    [components.faulty]
    fmu = "{faulty}"
    parameters = {{ fail_at = {FAIL_AT}, mode = {float(mode)} }}
    [components.pid]
    fmu = "{pid}"
    [recording]
    variables = ["faulty.y", "pid.i", "pid.error"]
    formats = ["csv", "mat"]
    """
    path = tmp_path / f"faulty{mode}.toml"
    path.write_text(textwrap.dedent(text))
    return path


def mock_scenario(tmp_path: Path, stop: float = 1.0, step: float = 1e-3, name: str = "mock.toml") -> Path:
    text = f"""
    connections = ["a.y -> b.u", "b.y -> a.u"]
    [experiment]
    stop = {stop}
    step = {step}
    [components.a]
    model = "ehsm.slaves.mock:linear"
    options = {{ A = [[0.0]], B = [[1.0]], C = [[1.0]], x0 = [1.0], inputs = ["u"], outputs = ["y"] }}
    [components.b]
    model = "ehsm.slaves.mock:linear"
    options = {{ A = [[0.0]], B = [[-1.0]], C = [[1.0]], x0 = [0.0], inputs = ["u"], outputs = ["y"] }}
    [recording]
    formats = ["csv", "mat"]
    """
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def assert_outputs_complete(out: Path) -> None:
    """Every file is whole: JSON parses, the CSV has full rows, the MAT file loads; no temporary file is left."""
    from scipy.io import loadmat

    for f in out.glob("*.json"):
        json.loads(f.read_text())
    if (out / "results.csv").exists():
        rows = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1, ndmin=2)
        assert np.isfinite(rows[:, 0]).all()
    if (out / "results.mat").exists():
        assert "time" in loadmat(str(out / "results.mat"))
    assert not [p.name for p in out.iterdir() if ".tmp" in p.name or p.name.startswith(".write-probe")]


@pytest.mark.parametrize("mode, component, words", [
    (0, "faulty", ["fmi2DoStep", "Discard", "failure injected"]),
    (1, "faulty", ["fmi2DoStep", "Fatal", "exception injected"]),
    (2, "faulty", ["non-finite output", "y = nan", "status OK"]),
])
def test_component_failing_at_a_chosen_time(tmp_path, fmus, faulty_fmu, run_cache, capsys, mode, component,
                                            words):
    out = tmp_path / "out"
    code = main(["run", str(faulty_scenario(tmp_path, faulty_fmu, fmus["PID"], mode)), "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 1 and "Traceback" not in err
    assert f"component '{component}'" in err and all(w in err for w in words), err
    out = tmp_path / "out.failed"  # a run that does not complete goes to <out>.failed
    report = json.loads((out / "error.json").read_text())
    assert report["error"]["component"] == component
    assert json.loads((out / "manifest.json").read_text())["status"] == "failed"
    t = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)[:, 0]
    # rows up to the last good communication point, FAIL_AT: the step from FAIL_AT fails (modes 0, 1), or
    # "succeeds" with y = NaN (mode 2) and the master stops before recording or passing on the NaN.
    assert abs(t[-1] - FAIL_AT) < 1e-9 and abs(report["last_good_time"] - FAIL_AT) < 1e-9
    assert np.isfinite(np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)).all()
    assert np.allclose(np.diff(t), STEP, rtol=1e-9)
    assert_outputs_complete(out)


def test_hung_fmu_is_aborted_by_the_call_timeout(tmp_path, fmus, faulty_fmu, run_cache):
    """mode 3 loops forever in do_step; experiment.call_timeout = 5 s (more than fmi2Instantiate takes on a loaded
    machine). The run goes in a child process so that a broken watchdog fails the test (after 120 s) instead of
    hanging the test session."""
    out = tmp_path / "out"
    scen = faulty_scenario(tmp_path, faulty_fmu, fmus["PID"], 3, extra="call_timeout = 5.0")
    t0 = time.monotonic()
    proc = subprocess.run([sys.executable, "-m", "ehsm.commands.cli", "run", str(scen), "--out", str(out)],
                          capture_output=True, text=True, timeout=120)
    wall = time.monotonic() - t0
    assert proc.returncode == 1, proc.stderr
    assert "did not return within experiment.call_timeout = 5 s" in proc.stderr and "'faulty'" in proc.stderr
    out = tmp_path / "out.failed"
    report = json.loads((out / "error.json").read_text())
    assert report["error"]["timeout"] is True and report["error"]["component"] == "faulty"
    t = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)[:, 0]
    assert abs(t[-1] - FAIL_AT) < 1e-9
    assert_outputs_complete(out)
    assert wall < 100  # generous: start-up and numba cache loading on a loaded machine, plus 5-6 s of timeout


def test_call_timeout_is_validated(tmp_path):
    scen = mock_scenario(tmp_path)
    scen.write_text(scen.read_text().replace("[experiment]", "[experiment]\ncall_timeout = -1.0"))
    from ehsm.errors import ScenarioError
    from ehsm.scenario.system import load_system

    with pytest.raises(ScenarioError, match=r"experiment.call_timeout\] expected a positive number"):
        load_system(scen)


def test_watchdog_does_not_fire_on_a_healthy_run(tmp_path, fmus, faulty_fmu, run_cache):
    """A healthy run with a timeout of 5 s (each call takes microseconds; fmi2Instantiate up to a second or two)
    completes; the timer and the SIGALRM handler are restored afterwards."""
    scen = faulty_scenario(tmp_path, faulty_fmu, fmus["PID"], 0, stop=0.05, extra="call_timeout = 5.0")
    before = signal.getsignal(signal.SIGALRM)
    res = run_scenario(scen, tmp_path / "o")
    assert res.status == "completed", res.message
    assert signal.getsignal(signal.SIGALRM) is before and signal.getitimer(signal.ITIMER_REAL) == (0.0, 0.0)


@contextlib.contextmanager
def tmpfs(path: Path, options: str):
    """Mount a tmpfs (root only); yields False if mounting is not possible here."""
    path.mkdir(parents=True, exist_ok=True)
    ok = os.geteuid() == 0 and subprocess.run(["mount", "-t", "tmpfs", "-o", options, "tmpfs", str(path)],
                                              capture_output=True).returncode == 0
    try:
        yield ok
    finally:
        if ok:
            subprocess.run(["umount", str(path)], capture_output=True)


def _flush_every_row(init):
    """Recorder.__init__ with the streamed CSV flushed at every row (the disk fills during the run, not at its end)."""
    def wrapped(self, *args, **kwargs):
        init(self, *args, **kwargs)
        self.flush_seconds = 0.0
    return wrapped


def test_disk_full_while_writing_results(tmp_path, monkeypatch):
    """results.csv (about 150 kB, streamed while the run goes) does not fit on a 64 kB file system: the CSV keeps the
    complete rows written before the disk filled (readable, never a cut line), the run goes on, every other file is
    complete or named as not written, the error names the file and ENOSPC, and the exit status is 1. Without mount
    rights the third batch of rows is made to fail with ENOSPC half-way instead."""
    from ehsm.observers import Recorder

    scen = mock_scenario(tmp_path, stop=2.0, step=1e-3)
    scen.write_text(scen.read_text().replace('formats = ["csv", "mat"]', 'formats = ["csv"]'))
    monkeypatch.setattr(Recorder, "__init__", _flush_every_row(Recorder.__init__))
    with tmpfs(tmp_path / "small", "size=64k") as mounted:
        out = tmp_path / "small" / "out"
        if not mounted:
            real_flush, calls = Recorder._flush, []

            def full(self):
                calls.append(1)
                if len(calls) == 3:       # half a line reaches the file, then the disk is full
                    os.write(self._file, b"0.1,0.")
                    self.write_error = OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(self.stream_path))
                    self._abandon()
                    return
                real_flush(self)
            monkeypatch.setattr(Recorder, "_flush", full)
        res = run_scenario(scen, out)
        assert res.status == "failed" and res.exit_code == 1
        out = res.out_dir  # <out>.failed
        assert "results.csv" in res.reason or "results" in res.reason
        assert "No space left on device" in res.message
        rows = (out / "results.csv").read_text().splitlines()
        assert 1 < len(rows) < 2002 and all(len(r.split(",")) == len(rows[0].split(",")) for r in rows)
        assert len(res.timeseries) == 2001                        # the run went on to the end
        # the rows kept may leave no room for the small files on a really full disk: each is written or named
        for name in ("manifest.json", "error.json"):
            if (out / name).exists():
                assert json.loads((out / name).read_text())["write_errors"][0].count("No space left") == 1
            else:
                assert f"cannot write {name}: No space left on device" in res.message
        assert_outputs_complete(out)


def test_unwritable_output_folder_fails_before_running(tmp_path, capsys):
    """A read-only output folder (read-only tmpfs as root, chmod otherwise): exit 1 with a message naming the
    folder, before any time is spent running."""
    scen = mock_scenario(tmp_path)
    with tmpfs(tmp_path / "ro", "ro,size=64k") as mounted:
        target = tmp_path / "ro"
        if not mounted:
            target.chmod(0o500)
        try:
            code = main(["run", str(scen), "--out", str(target / "out")])
        finally:
            if not mounted:
                target.chmod(0o700)
        err = capsys.readouterr().err
        assert code == 1 and "Traceback" not in err
        assert "not writable" in err and str(target / "out") in err or "Read-only file system" in err
        assert not (target / "out").exists()


def test_unwritable_existing_output_folder(tmp_path, capsys):
    """The output folder path runs through a regular file: a clear message and exit 1."""
    (tmp_path / "file").write_text("x")
    code = main(["run", str(mock_scenario(tmp_path)), "--out", str(tmp_path / "file" / "out")])
    err = capsys.readouterr().err
    assert code == 1 and "not writable" in err and "Traceback" not in err


def test_interrupt_while_writing_keeps_the_previous_files(tmp_path, monkeypatch):
    """A KeyboardInterrupt in the middle of writing the results (Ctrl-C after the run) leaves the previous run's
    folder as it was: the new run writes into out.partial, which is put in place only when complete."""
    from ehsm.observers import Recorder

    scen = mock_scenario(tmp_path, stop=0.5)
    out = tmp_path / "out"
    assert run_scenario(scen, out).status == "completed"
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real = Recorder.write_mat

    def interrupted(self, path, *columns):
        real(self, path, *columns)
        with open(path, "r+b") as f:
            f.truncate(100)
        raise KeyboardInterrupt

    monkeypatch.setattr(Recorder, "write_mat", interrupted)
    with pytest.raises(KeyboardInterrupt):
        run_scenario(scen, out, overrides={"experiment.stop": 0.25})
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert_outputs_complete(out)


def test_sigint_during_a_closed_loop_run(tmp_path, fmus, run_cache):
    """``ehsm run`` of the closed loop (HPS, EHSV, motor, PID) in a child process, SIGINT once results are being
    produced: exit status 130, a complete partial CSV and MAT, manifest status "interrupted"."""
    scen = Path(__file__).resolve().parents[2] / "scenarios" / "default.toml"
    text = scen.read_text()
    for name in ("HPS", "EHSV", "BentAxisMotor", "PID", "PDPI"):
        text = text.replace(f'"../dist/{name}.fmu"', f'"{fmus[name]}"')
    local = tmp_path / "default.toml"
    local.write_text(text)
    out = tmp_path / "out"
    env = dict(os.environ, EHSM_CACHE_DIR=str(run_cache))
    proc = subprocess.Popen([sys.executable, "-m", "ehsm.commands.cli", "run", str(local), "--out", str(out),
                             "--progress"], stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env)
    fd = proc.stderr.fileno()
    os.set_blocking(fd, False)

    def read() -> str:
        try:
            return os.read(fd, 1 << 16).decode("utf-8", "replace")
        except BlockingIOError:
            return ""

    try:
        t0 = time.monotonic()
        err = ""
        while "t = " not in err and time.monotonic() - t0 < 240:  # the progress line shows simulated time
            time.sleep(0.2)
            err += read()
            assert proc.poll() is None, err
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=120)
        os.set_blocking(fd, True)
        err += proc.stderr.read().decode("utf-8", "replace")
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert "interrupted" in err
    out = tmp_path / "out.failed"
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["status"] == "interrupted"
    t = np.loadtxt(out / "results.csv", delimiter=",", skiprows=1)[:, 0]
    assert 0 < t[-1] < 0.35
    assert_outputs_complete(out)
