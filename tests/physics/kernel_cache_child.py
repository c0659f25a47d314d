"""Child process of test_kernel_cache.py: step the named subsystems, print one JSON line of what numba did.

``python kernel_cache_child.py NAME=MODULE:CLASS...``: creates each subsystem (the physics class of the FMU NAME), takes
three steps of 1e-5 s, and prints ``{"compiled": [...], "stats": {...}, "warnings": [...], "outputs": {...},
"cache_root": ...}`` where ``compiled`` lists every numba compilation (numba's ``numba:compile`` events: nothing is
compiled when everything is loaded from the cache), ``stats`` the per-function cache hits and misses of numba's
dispatchers and ``writable`` whether a file can be created in the cache folder.
"""
import json
import os
import sys
import tempfile
import warnings


def main(argv):
    from numba.core import event

    compiled = []

    class Compilations(event.Listener):
        def on_start(self, ev):
            pass

        def on_end(self, ev):
            f = ev.data["dispatcher"].py_func
            compiled.append(f"{f.__module__}.{f.__qualname__}")

    event.register("numba:compile", Compilations())
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        import importlib

        from ehsm_physics import _numba_cache

        outputs = {}
        for arg in argv:
            name, _, spec = arg.partition("=")
            module, _, cls = spec.partition(":")
            model = getattr(importlib.import_module(module), cls)()
            for k in range(3):
                model.step(k * 1e-5, 1e-5)
            outputs[name] = [float(v).hex() for v in model.y]
    try:
        tempfile.TemporaryFile(dir=_numba_cache.cache_root()).close()
        writable = True
    except OSError:
        writable = False
    print(json.dumps({"writable": writable, "compiled": compiled, "stats": _numba_cache.cache_statistics(),
                      "warnings": [f"{w.category.__name__}: {w.message}" for w in caught],
                      "outputs": outputs, "cache_root": str(_numba_cache.cache_root()),
                      "package": os.path.dirname(_numba_cache.__file__)}))


if __name__ == "__main__":
    main(sys.argv[1:])
