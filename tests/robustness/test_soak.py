"""Soak: repeated instantiate / initialise / step / free cycles of every FMU in one process, and a closed-loop
run, with resident memory (VmRSS) and open file descriptors sampled in a fresh child process (``soak.py``).

The leak the cycles are for is an instance (the pythonfmu slave and its subsystem) that outlives its cycle. Measured
with ``soak.py --keep-instances`` (every instance kept alive), it adds 0.07-0.15 MB per cycle, every cycle, the
smallest for PID, PDPI and SignalSource; a correct cycle adds nothing once the kernels are loaded (the RSS does not
move over the cycles, apart from the allocator's occasional arena step of about 2 MB). So the bound is on the
median growth per cycle over 12 cycles sampled one by one after a warm-up of 3: below 0.02 MB, under a third of
the smallest leak, and a few arena steps cannot move the median of 12 intervals. ``test_a_kept_instance_is_caught``
runs that leak on PID and requires at least twice the bound, so a leak grown too small to be caught fails it
instead of passing unseen. The whole growth after the warm-up stays below 6 MB (three arena steps): an average
above 0.5 MB per cycle fails, as with the earlier 16 MB over 30 cycles, however the growth is spread.
``bench/robustness.py`` runs 1,000 cycles per FMU and reports MB per 1,000.
Extraction: every FMU is extracted once into the SHA-keyed cache; nothing is left in the temporary folder.
"""
from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

SOAK = Path(__file__).resolve().parent / "soak.py"
ROOT = Path(__file__).resolve().parents[2]


def run_soak(args, tmp_path, cache, timeout=600) -> dict:
    tmp = tmp_path / "tmpdir"
    tmp.mkdir(exist_ok=True)
    env = dict(os.environ, TMPDIR=str(tmp), EHSM_CACHE_DIR=str(cache))
    proc = subprocess.run([sys.executable, str(SOAK), *map(str, args)], capture_output=True, text=True,
                          env=env, timeout=timeout)
    line = next((x for x in proc.stdout.splitlines() if x.startswith("SOAK ")), None)
    assert proc.returncode == 0 and line, proc.stderr[-3000:]
    assert not list(tmp.iterdir()), f"left in the temporary folder: {list(tmp.iterdir())}"
    return json.loads(line[5:])


def cache_is_clean(cache: Path) -> None:
    """Only complete SHA-256 folders (and the numba kernel cache): no half-extracted temporary folder."""
    for p in cache.iterdir():
        assert p.name == "numba" or re.fullmatch(r"[0-9a-f]{64}", p.name), p
        if p.name != "numba":
            assert (p / "modelDescription.xml").is_file()


CYCLES = 15
"""A warm-up of 3 cycles (``soak.py``: at least 3), then 12 sampled one by one."""
MEDIAN_GROWTH_BOUND_MB = 0.02
"""Median RSS growth per cycle above which a cycle leaks (the smallest kept instance adds about 0.07 MB)."""
TOTAL_GROWTH_BOUND_MB = 6.0


def test_instantiate_free_cycles_do_not_leak(fmus, tmp_path, run_cache):
    res = run_soak(["cycles", CYCLES, *fmus.values()], tmp_path, run_cache)
    assert set(res) == set(fmus)
    for name, r in res.items():
        assert r["non_finite"] == 0, name
        assert r["fds_end"] <= r["fds_warm"], (name, r["samples"])
        assert r["rss_median_growth_mb_per_cycle"] < MEDIAN_GROWTH_BOUND_MB, (name, r["samples"])
        assert r["rss_end_mb"] - r["rss_warm_mb"] < TOTAL_GROWTH_BOUND_MB, (name, r["samples"])
    # pythonfmu adds the resources folder to sys.path at every fmi2Instantiate; the prologue drops the repeats,
    # so after 15 instantiations of each FMU there is one entry per FMU, not one per instantiation
    assert max(r["sys_path_growth"] for r in res.values()) <= len(fmus)
    cache_is_clean(run_cache)
    assert len([p for p in run_cache.iterdir() if p.name != "numba"]) == len(fmus)


def test_a_kept_instance_is_caught(fmus, tmp_path, run_cache):
    """The leak of the cycles above on the FMU whose instance is among the smallest (PID): every instance kept
    alive after terminate. Its median growth per cycle must exceed the bound twice over."""
    r = run_soak(["cycles", CYCLES, "--keep-instances", fmus["PID"]], tmp_path, run_cache)["PID"]
    assert r["rss_median_growth_mb_per_cycle"] > 2 * MEDIAN_GROWTH_BOUND_MB, r["samples"]


def test_closed_loop_run_memory_and_descriptors_stay_flat(fmus, tmp_path, run_cache):
    """The two-axis closed loop of scenarios/default.toml (8 FMUs) for 0.3 s, 3,000 steps: RSS growth between 20 %
    and 100 % of the run below 8 MB (the recorder adds about 15 columns x 8 bytes per recorded row, well under
    1 MB here), no file descriptor opened for good."""
    text = (ROOT / "scenarios" / "default.toml").read_text()
    for name in ("HPS", "EHSV", "BentAxisMotor", "PID", "PDPI"):
        text = text.replace(f'"../dist/{name}.fmu"', f'"{fmus[name]}"')
    scen = tmp_path / "default.toml"
    scen.write_text(text)
    r = run_soak(["loop", scen, 0.3], tmp_path, run_cache)
    assert r["status"] == "completed", r["reason"]
    assert r["ticks_between"] >= 2000, r          # sampled every 500 steps: growth measured over most of the run
    assert r["rss_growth_mb"] < 8.0 and r["fds_end"] <= r["fds_start"], r
    cache_is_clean(run_cache)


def test_fmpy_extract_in_tests_is_cleaned_up(fmus, tmp_path):
    """fmpy.extract makes a temporary folder per call; the FMU test helpers remove theirs. Checked here for the
    pattern they use (extract, load, free, rmtree) with a private TMPDIR."""
    tmp = tmp_path / "t"
    tmp.mkdir()
    code = f"""
import shutil, sys
sys.path.insert(0, {str(ROOT / 'tests' / 'fmu')!r})
from fmu_testing import Instance
inst = Instance({str(fmus['PID'])!r})
inst.init() if hasattr(inst, 'init') else None
inst.close() if hasattr(inst, 'close') else None
"""
    env = dict(os.environ, TMPDIR=str(tmp))
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert not list(tmp.iterdir()), list(tmp.iterdir())


def test_the_robustness_doc_quotes_the_soak_bounds():
    text = " ".join((ROOT / "docs" / "robustness.md").read_text().split())
    assert (f"The default test runs {CYCLES} cycles per FMU and bounds the median RSS growth per cycle at "
            f"{MEDIAN_GROWTH_BOUND_MB:g} MB") in text
