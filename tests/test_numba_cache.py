"""The numba cache key covers every kernel file of the package (tiltrotor_drake/_numba_cache.py)."""

from __future__ import annotations

import pathlib

from numba.core import caching

import tiltrotor_drake
from tiltrotor_drake import _numba_cache
from tiltrotor_drake.control import fast_mpc, fast_qp


def test_package_kernels_use_the_stamped_locator_and_others_do_not():
    for kernel in (fast_qp._step, fast_mpc.sample):
        locator = kernel._cache._impl._locator
        assert getattr(type(locator), "_tiltrotor_package_stamp", False)
        own, package = locator.get_source_stamp()
        assert package == _numba_cache.stamp(locator._py_file)
    outside = pathlib.Path(caching.__file__)
    for cls in caching.CacheImpl._locator_classes:
        if getattr(cls, "_tiltrotor_package_stamp", False):
            assert cls.from_function(fast_qp._step.py_func, str(outside)) is None


def test_a_kernel_stamp_follows_the_kernel_files_it_imports_and_only_those(tmp_path, monkeypatch):
    root = tmp_path / "tiltrotor_drake"
    (root / "control").mkdir(parents=True)
    files = {
        "control/callee.py": "from numba import njit\n@njit\ndef f(): return 1\n",
        "control/caller.py": "from numba import njit\nfrom tiltrotor_drake.control import callee\n@njit\ndef g(): return 2\n",
        "control/other.py": "from numba import njit\n@njit\ndef h(): return 3\n",
        "control/plain.py": "x = 1\n",
    }
    for name, text in files.items():
        (root / name).write_text(text)
    monkeypatch.setattr(_numba_cache, "_ROOT", root)

    def stamps():
        for cached in (_numba_cache.stamp, _numba_cache.dependencies, _numba_cache._kernel_files):
            cached.cache_clear()
        return {k: _numba_cache.stamp(str(root / k)) for k in ("control/caller.py", "control/other.py")}

    try:
        first = stamps()
        (root / "control/plain.py").write_text("x = 2\n")
        assert stamps() == first  # not a kernel file
        (root / "control/callee.py").write_text("from numba import njit\n@njit\ndef f(): return 9\n")
        second = stamps()
        assert second["control/caller.py"] != first["control/caller.py"]  # its callee changed
        assert second["control/other.py"] == first["control/other.py"]  # does not import it: kept
    finally:
        for cached in (_numba_cache.stamp, _numba_cache.dependencies, _numba_cache._kernel_files):
            cached.cache_clear()


def test_the_real_kernel_graph():
    root = _numba_cache._ROOT
    kernels = _numba_cache._kernel_files()
    assert {root / "control/fast_qp.py", root / "control/fast_mpc.py", root / "control/daqp_c.py",
            root / "model/_generated_model_float.py"} <= kernels
    assert root / "control/mpc.py" not in kernels
    deps = _numba_cache.dependencies(str(root / "control/fast_mpc.py"))
    assert {root / "control/fast_qp.py", root / "control/fast_heading.py", root / "control/daqp_c.py"} <= deps
    assert root / "model/_generated_model_float.py" not in _numba_cache.dependencies(str(root / "control/fast_qp.py"))
    assert root / "model/_generated_model_float.py" in _numba_cache.dependencies(str(root / "model/_reference_kernel.py"))


def test_install_is_idempotent():
    before = list(caching.CacheImpl._locator_classes)
    assert _numba_cache.install()
    assert caching.CacheImpl._locator_classes == before
    assert tiltrotor_drake.__name__ == "tiltrotor_drake"


def test_the_package_does_not_import_numba_but_stamps_kernels_defined_after_it():
    """``import tiltrotor_drake`` leaves numba alone (a command line starts 0.3 s sooner); numba's first import
    installs the stamped locators before any kernel module defines a cached function."""
    import json
    import subprocess
    import sys

    code = ("import json, sys\n"
            "import tiltrotor_drake\n"
            "before = 'numba' in sys.modules\n"
            "from tiltrotor_drake.control import fast_heading, fast_qp\n"
            "locators = [type(k._cache._impl._locator) for k in (fast_qp._step, fast_heading.prepare)]\n"
            "print(json.dumps([before, [getattr(c, '_tiltrotor_package_stamp', False) for c in locators]]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert json.loads(out.stdout.splitlines()[-1]) == [False, [True, True]]
