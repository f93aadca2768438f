"""numba's on-disk kernel cache, keyed on every kernel source file of the package.

numba keys a cached function on its own source file only (its caching notes list it as a
limitation: invalidation does not see a change in a function defined in another file). A
kernel that calls a jitted function of another module (the controller sample of
``control/fast_mpc.py`` calls the QP kernel of ``control/fast_qp.py`` and the heading
kernels of ``control/fast_heading.py``) would keep running the old callee after that module
changed. :func:`install` puts cache locators in front of numba's own that, for this
package's files only, add to the freshness stamp the hash of the file and of every kernel
file of the package it imports, transitively (:func:`stamp`): editing a kernel file
recompiles the kernels that can call into it, and no others. Functions outside the package
are cached as numba always does.

numba has no public way to extend a cache key. ``NUMBA_CACHE_DIR`` only moves every cache;
``NUMBA_CACHE_LOCATOR_CLASSES`` (recent numba) selects locators by an environment variable,
which every child process inherits, and numba then refuses to cache anything in a child
whose Python cannot import the named classes. So this module (and only this module) uses
numba's caching internals, listed in :data:`NUMBA_INTERNALS`; ``tests/test_numba_cache.py``
checks each of them and names numba's version when one has changed. If they are not as
expected at run time, nothing is installed and numba caches as it always does; a
``NUMBA_CACHE_LOCATOR_CLASSES`` set by the user also takes precedence over these locators.

Importing this module does not import numba (0.3 s, on the way of every command line start): the
locators are installed right after numba's own import (:func:`install_after_numba`), before any
kernel module can define a cached function.
"""

from __future__ import annotations

import functools
import hashlib
import importlib.abc
import importlib.util
import pathlib
import re
import sys

_ROOT = pathlib.Path(__file__).resolve().parent

#: What this module relies on in ``numba.core.caching`` and the dispatcher (checked by the tests).
NUMBA_INTERNALS = (
    "CacheImpl._locator_classes: the list of locator classes CacheImpl(py_func) tries in order, the first "
    "whose from_function returns a locator wins",
    "UserProvidedCacheLocator, InTreeCacheLocator, UserWideCacheLocator: __init__(py_func, py_file), "
    "classmethod from_function(py_func, py_file) (None: not this locator), get_source_stamp()",
    "Dispatcher.stats.cache_path: the directory of a cached dispatcher's index, <module>.<qualname>-*.nbi",
)


#: What marks a file that defines kernels (only these are hashed).
_KERNEL_MARKS = (b"njit", b"@intrinsic", b"numba.jit")
_IMPORT = re.compile(rb"^[ \t]*(?:from|import)[ \t]+(tiltrotor_drake(?:\.\w+)*)"
                     rb"(?:[ \t]+import[ \t]+(?:\(([\w\s,]+)\)|([\w \t,]+)))?", re.MULTILINE)


def _module_file(module: str) -> pathlib.Path | None:
    parts = module.split(".")[1:]
    if not parts:
        return None
    rel = pathlib.Path(*parts)
    for candidate in (_ROOT / rel.with_suffix(".py"), _ROOT / rel / "__init__.py"):
        if candidate.is_file():
            return candidate
    return None


@functools.cache
def _kernel_files() -> frozenset[pathlib.Path]:
    return frozenset(p for p in _ROOT.rglob("*.py") if any(mark in p.read_bytes() for mark in _KERNEL_MARKS))


@functools.cache
def dependencies(py_file: str) -> frozenset[pathlib.Path]:
    """``py_file`` and the package's kernel files it imports, directly or through other kernel files."""
    kernels = _kernel_files()
    start = pathlib.Path(py_file).resolve()
    seen, todo = {start}, [start]
    while todo:
        data = todo.pop().read_bytes()
        for match in _IMPORT.finditer(data):
            module = match.group(1).decode()
            names = (match.group(2) or match.group(3) or b"").decode().replace(",", " ").split()
            for name in [module] + [f"{module}.{n}" for n in names]:  # ``from pkg import module`` names a module
                path = _module_file(name)
                if path is not None and path in kernels and path not in seen:
                    seen.add(path)
                    todo.append(path)
    return frozenset(seen)


@functools.cache
def stamp(py_file: str) -> str:
    """sha256 over the contents of :func:`dependencies` of ``py_file`` (sorted by path)."""
    digest = hashlib.sha256()
    for path in sorted(dependencies(py_file)):
        digest.update(path.name.encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def _inside(py_file: str) -> bool:
    try:
        return pathlib.Path(py_file).resolve().is_relative_to(_ROOT)
    except (OSError, ValueError):
        return False


def install() -> bool:
    """Put the package-stamped locators first in numba's list (once); False when numba's API differs."""
    try:
        from numba.core import caching

        classes = caching.CacheImpl._locator_classes
        bases = (caching.UserProvidedCacheLocator, caching.InTreeCacheLocator, caching.UserWideCacheLocator)
    except (ImportError, AttributeError):
        return False
    if not isinstance(classes, list):
        return False
    if any(getattr(c, "_tiltrotor_package_stamp", False) for c in classes):
        return True
    classes[0:0] = [_stamped(base) for base in bases]
    return True


def _stamped(base: type) -> type:
    """``base`` (a numba locator class) for the package's files only, its source stamp extended by :func:`stamp`."""

    def __init__(self, py_func, py_file):
        base.__init__(self, py_func, py_file)
        #: The kernel's source file (the key of :func:`stamp`).
        self.package_file = py_file

    def from_function(cls, py_func, py_file):
        return super(cls, cls).from_function.__func__(cls, py_func, py_file) if _inside(py_file) else None

    def get_source_stamp(self):
        return (base.get_source_stamp(self), stamp(self.package_file))

    return type(f"Package{base.__name__}", (base,), {
        "_tiltrotor_package_stamp": True, "__init__": __init__, "from_function": classmethod(from_function),
        "get_source_stamp": get_source_stamp})


def has_cache_index(dispatcher) -> bool:
    """Whether numba has an on-disk cache index for ``dispatcher`` (it may still be stale); True when that
    cannot be told (not a cached dispatcher, or numba's layout differs)."""
    try:
        cache_path = dispatcher.stats.cache_path
        name = f"{dispatcher.py_func.__module__.rsplit('.', 1)[-1]}.{dispatcher.py_func.__qualname__}-"
        return cache_path is None or any(pathlib.Path(cache_path).glob(f"{name}*.nbi"))
    except (AttributeError, OSError):
        return True


class _AfterNumba(importlib.abc.MetaPathFinder):
    """Finds ``numba`` once, as the other finders would, and installs the locators when it has been executed."""

    def find_spec(self, name, path=None, target=None):
        if name != "numba":
            return None
        sys.meta_path.remove(self)  # once; and find_spec below does not come back here
        spec = importlib.util.find_spec(name)
        if spec is None or spec.loader is None or not hasattr(spec.loader, "exec_module"):
            return spec
        loader, execute = spec.loader, spec.loader.exec_module

        def exec_module(module, _execute=execute):
            _execute(module)
            install()

        loader.exec_module = exec_module
        return spec


def install_after_numba() -> None:
    """Install the locators now if numba is imported, else right after its import (before any kernel is defined)."""
    if "numba" in sys.modules:
        install()
    elif not any(isinstance(f, _AfterNumba) for f in sys.meta_path):
        sys.meta_path.insert(0, _AfterNumba())


install_after_numba()  # on import (tiltrotor_drake/__init__.py imports this first)
