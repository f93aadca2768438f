"""The numba cache key covers every kernel file of the package (tiltrotor_drake/_numba_cache.py)."""

from __future__ import annotations

import inspect
import pathlib
import sys

import numba
from numba.core import caching, dispatcher

import tiltrotor_drake
from tiltrotor_drake import _numba_cache
from tiltrotor_drake.control import fast_mpc, qp_step_kernels


def test_package_kernels_use_the_stamped_locator_and_others_do_not():
    for kernel in (qp_step_kernels.qp_step, fast_mpc.sample):
        locator = kernel._cache._impl._locator
        assert getattr(type(locator), "_tiltrotor_package_stamp", False)
        own, package = locator.get_source_stamp()
        assert package == _numba_cache.stamp(locator.package_file)
    outside = pathlib.Path(caching.__file__)
    for cls in caching.CacheImpl._locator_classes:
        if getattr(cls, "_tiltrotor_package_stamp", False):
            assert cls.from_function(qp_step_kernels.qp_step.py_func, str(outside)) is None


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
    assert {root / "control/qp_kernels.py", root / "control/qp_layout.py", root / "control/fast_mpc.py",
            root / "control/daqp_c.py", root / "model/_generated_model_float.py"} <= kernels
    assert root / "control/mpc/controller.py" not in kernels and root / "control/fast_qp.py" not in kernels
    deps = _numba_cache.dependencies(str(root / "control/fast_mpc.py"))
    assert {root / "control/qp_step_kernels.py", root / "control/qp_kernels.py", root / "control/qp_layout.py",
            root / "control/fast_heading.py",
            root / "control/daqp_c.py"} <= deps
    assert root / "model/_generated_model_float.py" not in _numba_cache.dependencies(str(root / "control/qp_kernels.py"))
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
            "from tiltrotor_drake.control import fast_heading, qp_step_kernels\n"
            "locators = [type(k._cache._impl._locator) for k in (qp_step_kernels.qp_step, fast_heading.prepare)]\n"
            "print(json.dumps([before, [getattr(c, '_tiltrotor_package_stamp', False) for c in locators]]))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=True)
    assert json.loads(out.stdout.splitlines()[-1]) == [False, [True, True]]


def _internal(what: str) -> str:
    return (f"numba {numba.__version__}: {what} is not as tiltrotor_drake/_numba_cache.py expects "
            "(see NUMBA_INTERNALS there); the package's kernels would be cached under numba's own key")


def test_the_numba_internals_it_relies_on_are_there():
    """Each entry of _numba_cache.NUMBA_INTERNALS, checked on the installed numba: a change fails here by name."""
    classes = getattr(getattr(caching, "CacheImpl", None), "_locator_classes", None)
    assert isinstance(classes, list), _internal("numba.core.caching.CacheImpl._locator_classes (a list)")
    assert "_locator_classes" in inspect.getsource(caching.CacheImpl.__init__), \
        _internal("CacheImpl.__init__ walking self._locator_classes")
    for name in ("UserProvidedCacheLocator", "InTreeCacheLocator", "UserWideCacheLocator"):
        base = getattr(caching, name, None)
        assert isinstance(base, type) and base in classes, _internal(f"numba.core.caching.{name} in _locator_classes")
        assert list(inspect.signature(base.__init__).parameters) == ["self", "py_func", "py_file"], \
            _internal(f"{name}.__init__(self, py_func, py_file)")
        method = inspect.getattr_static(base, "from_function")
        assert isinstance(method, classmethod) and \
            list(inspect.signature(method.__func__).parameters) == ["cls", "py_func", "py_file"], \
            _internal(f"classmethod {name}.from_function(cls, py_func, py_file)")
        assert list(inspect.signature(base.get_source_stamp).parameters) == ["self"], \
            _internal(f"{name}.get_source_stamp(self)")
    assert isinstance(inspect.getattr_static(dispatcher.Dispatcher, "stats", None), property), \
        _internal("numba.core.dispatcher.Dispatcher.stats")


def test_has_cache_index_sees_the_index_numba_writes(tmp_path, monkeypatch):
    """A cached function outside the package: no index before its first call, numba's index after it."""
    import importlib

    (tmp_path / "tiltrotor_probe_kernel.py").write_text("import numba\n@numba.njit(cache=True)\ndef f(x):\n    return x + 1\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    module = importlib.import_module("tiltrotor_probe_kernel")
    try:
        assert "cache_path" in module.f.stats._fields and pathlib.Path(module.f.stats.cache_path).is_dir(), \
            _internal("Dispatcher.stats.cache_path (the directory of the cache index)")
        assert _numba_cache.has_cache_index(module.f) is False
        assert module.f(1) == 2
        assert _numba_cache.has_cache_index(module.f), \
            _internal(f"the cache index file name <module>.<qualname>-*.nbi (found: {sorted(tmp_path.rglob('*.nb*'))})")
    finally:
        sys.modules.pop("tiltrotor_probe_kernel", None)
    assert _numba_cache.has_cache_index(object()) is True  # not a numba dispatcher: cannot tell, say nothing

    @numba.njit(cache=False)
    def uncached(x):
        return x

    assert _numba_cache.has_cache_index(uncached) is True  # not cached: nothing to tell
