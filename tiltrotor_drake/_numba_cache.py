"""numba's on-disk kernel cache, keyed on every kernel source file of the package.

numba keys a cached function on its own source file only: a kernel that calls a jitted
function of another module (the controller sample of ``control/fast_mpc.py`` calls the QP
kernel of ``control/fast_qp.py`` and the heading kernels of ``control/fast_heading.py``)
would keep running the old callee after that module changed. :func:`install` puts cache
locators in front of numba's own that, for this package's files only, add to the
freshness stamp the hash of the file and of every kernel file of the package it imports,
transitively (:func:`stamp`): editing a kernel file recompiles the kernels that can call
into it, and no others. Functions outside the package are cached as numba always does.
If numba's caching internals are not as expected, nothing is installed.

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
    if any(getattr(c, "_tiltrotor_package_stamp", False) for c in classes):
        return True
    stamped = []
    for base in bases:
        def from_function(cls, py_func, py_file, _base=base):
            if not _inside(py_file):
                return None
            return super(cls, cls).from_function.__func__(cls, py_func, py_file)

        def get_source_stamp(self, _base=base):
            return (_base.get_source_stamp(self), stamp(self._py_file))

        stamped.append(type(f"Package{base.__name__}", (base,), {
            "_tiltrotor_package_stamp": True, "from_function": classmethod(from_function),
            "get_source_stamp": get_source_stamp}))
    classes[0:0] = stamped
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
