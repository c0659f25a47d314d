"""The persistent kernel cache (ehsm_physics._numba_cache, integrator.specialise) across processes.

Every check runs subsystems in fresh child processes (kernel_cache_child.py) and asserts on numba's own record of
what it did: its ``numba:compile`` events and its dispatchers' cache-hit statistics, never on time.
"""
from __future__ import annotations

import json
import os
import shutil
import stat
import subprocess
import sys
import tempfile
from pathlib import Path

import pytest

from ehsm_fmi.catalog import catalogue

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent.parent
CHILD = HERE / "kernel_cache_child.py"
SPECS = {e.name: f"{e.module}:{e.cls}" for e in catalogue().values()}
"""FMU name -> its physics class, as the child imports it (the child imports nothing but the physics)."""
ALL = list(SPECS)
STEPPERS = [f"ehsm_physics.integrator._sdirk2_work[ehsm_physics.{rhs}]" for rhs in
            ("supply.hps_rhs", "supply.shared_hps_rhs", "servo_valve.ehsv_rhs",
             "motor.motor_tlm_rhs,ehsm_physics.motor.motor_tlm_jacobian")]
"""The steppers the FMUs run, by qualified name: the rhs, and the subsystem's own Jacobian where it has one."""


def _without_root_override() -> list[str]:
    """Command prefix under which file permissions bind: root loses CAP_DAC_OVERRIDE (util-linux setpriv)."""
    if os.geteuid() != 0:
        return []
    setpriv = shutil.which("setpriv")
    if setpriv is None:
        pytest.fail("running as root: a read-only folder needs setpriv (util-linux) to drop CAP_DAC_OVERRIDE")
    return [setpriv, "--bounding-set=-dac_override,-dac_read_search", "--"]


def _child_args(names) -> list[str]:
    return [f"{n}={SPECS[n]}" for n in names]


def _start(cache, names, package_parent=ROOT, read_only=False):
    env = dict(os.environ, EHSM_CACHE_DIR=str(cache), PYTHONPATH=str(package_parent))
    cmd = (_without_root_override() if read_only else []) + [sys.executable, str(CHILD)] + _child_args(names)
    return subprocess.Popen(cmd, env=env, cwd=tempfile.gettempdir(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _result(proc, timeout=900):
    out, err = proc.communicate(timeout=timeout)
    assert proc.returncode == 0, err[-3000:]
    return json.loads(out.strip().splitlines()[-1])


def _run(cache, names, **kw):
    return _result(_start(cache, names, **kw))


def _copy_package(dest: Path) -> Path:
    shutil.copytree(ROOT / "ehsm_physics", dest / "ehsm_physics", ignore=shutil.ignore_patterns("__pycache__"))
    return dest


def _make_read_only(path: Path) -> None:
    for p in [path, *path.rglob("*")]:
        p.chmod(stat.S_IRUSR | stat.S_IRGRP | stat.S_IROTH |
                (stat.S_IXUSR | stat.S_IXGRP | stat.S_IXOTH if p.is_dir() else 0))


@pytest.fixture(scope="module")
def base():
    path = Path(tempfile.mkdtemp(prefix="ehsm-kernel-cache-"))
    yield path
    for p in [path, *path.rglob("*")]:
        if not p.is_symlink():
            p.chmod(0o755)
    shutil.rmtree(path, ignore_errors=True)


@pytest.fixture(scope="module")
def filled(base):
    """An empty cache filled by two processes at once (all subsystems, and a subset): (cache, their results)."""
    cache = base / "cache"
    procs = [_start(cache, ALL), _start(cache, ["EHSV", "HPS"])]
    results = [_result(p) for p in procs]
    for r in results:
        assert r["compiled"], "an empty cache must compile"
        assert not r["warnings"]
    assert results[1]["outputs"]["EHSV"] == results[0]["outputs"]["EHSV"]
    return cache, results[0]


def test_a_second_process_loads_every_kernel_from_the_cache(filled):
    cache, first = filled
    second = _run(cache, ALL)
    assert second["compiled"] == []
    assert second["stats"] and all(s["misses"] == 0 and s["hits"] > 0 for s in second["stats"].values()), \
        {k: s for k, s in second["stats"].items() if s["misses"] or not s["hits"]}
    for name in STEPPERS:
        assert second["stats"][name]["hits"] >= 1, name
    assert second["outputs"] == first["outputs"]
    assert not second["warnings"] and second["writable"]


def test_a_copy_of_the_package_in_a_fresh_folder_shares_the_cache(filled, base):
    """What a host does with an FMU: its bundled package extracted to a new folder each time."""
    cache, first = filled
    copy = _copy_package(base / "extracted")
    r = _run(cache, ALL, package_parent=copy)
    assert Path(r["package"]).resolve() == (copy / "ehsm_physics").resolve()
    assert r["compiled"] == [] and r["cache_root"] == first["cache_root"]
    assert r["outputs"] == first["outputs"]


def test_a_changed_physics_source_is_never_served_a_stale_kernel(filled, base):
    """The servo valve's stepper inlines the orifice law of fluid.py: a change there alone must recompile it."""
    cache, first = filled
    copy = _copy_package(base / "changed")
    fluid = copy / "ehsm_physics" / "fluid.py"
    fluid.write_text(fluid.read_text() + (
        "\n\n_unchanged_orifice_flow = orifice_flow\n\n\n@njit(cache=True)\ndef orifice_flow(K, dp, dp_t):\n"
        "    return 2.0 * _unchanged_orifice_flow(K, dp, dp_t)\n"))
    r = _run(cache, ["EHSV"], package_parent=copy)
    assert r["cache_root"] != first["cache_root"]
    assert "ehsm_physics.integrator._sdirk2_work[ehsm_physics.servo_valve.ehsv_rhs]" in r["compiled"]
    assert r["stats"]["ehsm_physics.integrator._sdirk2_work[ehsm_physics.servo_valve.ehsv_rhs]"]["hits"] == 0
    assert r["outputs"]["EHSV"] != first["outputs"]["EHSV"]
    again = _run(cache, ["EHSV"], package_parent=copy)
    assert again["compiled"] == [] and again["outputs"] == r["outputs"]


def test_a_read_only_filled_cache_is_used_without_a_warning(filled, base):
    cache, first = filled
    ro = base / "read-only-filled"
    shutil.copytree(cache, ro)
    _make_read_only(ro)
    r = _run(ro, ALL, read_only=True)
    assert not r["writable"]
    assert r["compiled"] == [] and not r["warnings"]
    assert r["outputs"] == first["outputs"]


@pytest.mark.parametrize("kind", ["read-only", "cannot be created"])
def test_an_unwritable_cache_still_runs_with_one_warning(filled, base, kind):
    _, first = filled
    if kind == "read-only":
        cache = base / "read-only-empty"
        cache.mkdir()
        _make_read_only(cache)
    else:
        blocker = base / "a-file"
        blocker.write_text("not a folder")
        cache = blocker / "cache"
    r = _run(cache, ["PID", "Throttle"], read_only=True)
    assert not r["writable"]
    assert r["compiled"]
    assert len(r["warnings"]) == 1 and r["warnings"][0].startswith("KernelCacheWarning: ") and \
        str(cache) in r["warnings"][0], r["warnings"]
    assert r["outputs"] == {k: first["outputs"][k] for k in ("PID", "Throttle")}


def _start_without_private_api(cache, names):
    """The child with numba's private caching class removed before ehsm_physics is imported (a numba that no
    longer has it)."""
    code = ("import runpy, sys\nimport numba.core.caching as c\ndel c._SourceFileBackedLocatorMixin\n"
            f"sys.argv = ['child', *{_child_args(names)!r}]\nrunpy.run_path({str(CHILD)!r}, run_name='__main__')\n")
    env = dict(os.environ, EHSM_CACHE_DIR=str(cache), PYTHONPATH=str(ROOT))
    env.pop("NUMBA_CACHE_DIR", None)
    return subprocess.Popen([sys.executable, "-c", code], env=env, cwd=tempfile.gettempdir(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def test_without_numbas_private_caching_api_numbas_own_locators_keep_the_kernels(base):
    """The fallback: one warning naming what is missing, the outputs of the normal cache to the bit, and the kernels
    cached by numba's own locators under this package content's folder, so that a second process compiles
    nothing."""
    cache = base / "fallback"
    normal = _start(base / "normal-throttle", ["Throttle"])
    first = _result(_start_without_private_api(cache, ["Throttle"]))
    reference = _result(normal)
    assert not reference["warnings"] and reference["compiled"]
    assert first["compiled"]
    assert len(first["warnings"]) == 1 and "_SourceFileBackedLocatorMixin" in first["warnings"][0], first["warnings"]
    assert first["outputs"]["Throttle"] == reference["outputs"]["Throttle"]
    assert any(Path(first["cache_root"]).rglob("*.nbi")), "numba's own locators cached nothing under cache_root()"
    second = _result(_start_without_private_api(cache, ["Throttle"]))
    assert second["compiled"] == [] and second["outputs"] == first["outputs"]
