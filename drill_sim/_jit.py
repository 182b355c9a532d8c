"""The numba decorators of every kernel, stated once.

* ``cache=True``: compiled once per machine, loaded from the cache afterwards (:data:`CACHE_DIR`);
* ``nogil=True``: a batch of steps releases the GIL, so a node's executor keeps serving ROS;
* ``fastmath=False``: IEEE arithmetic, so runs are bit-identical on one machine;
* ``error_model="numpy"``: a float division by zero gives inf/NaN as numpy does instead of
  raising ``ZeroDivisionError`` from inside a kernel. The steppers treat a non-finite trial as
  a failed Newton step (retried with a shorter step, then a :class:`~drill_sim.errors.SolverError`
  that names the cause), which a Python exception out of numba would bypass. It also drops
  the per-division zero checks.

**Where the cache lives, and why not where numba puts it.** numba keys a cached kernel on the
source of its own file only. A kernel's machine code also holds the kernels it calls from other
files and their constants (``hht_step`` in stepping/_kernels.py inlines the wall contact of
physics/_kernels.py), so after an edit or a ``git pull`` that changed only physics/_kernels.py
numba loaded the old step, old physics included, without a word (it happened while this was
written). The cache directory therefore carries a fingerprint of every file whose code or
constants a kernel's machine code holds (:data:`KERNEL_SOURCES`): any change to one of them
starts a fresh cache. It is ``$NUMBA_CACHE_DIR/drill_sim-<fingerprint>`` when that variable is
set, else ``__pycache__/numba-<fingerprint>`` inside the package if writable, else
``~/.cache/drill_sim/numba-<fingerprint>`` (``$XDG_CACHE_HOME``). Older fingerprints beside a
new one are removed. Inside it a kernel's file is found by its place in the package, not its
absolute path (:class:`PackageCacheLocator`), so a copy of the same sources (a colcon install,
an image) loads the kernels compiled for them. Only the kernels decorated here use it: numba's
own settings are restored after each decoration, so other numba code in the process caches as
it would.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import tempfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numba
from numba.core import config as numba_config
from numba.core.caching import UserProvidedCacheLocator

PACKAGE = Path(__file__).resolve().parent

#: The files whose code or constants end up in a kernel's machine code (paths in the package).
KERNEL_SOURCES = (
    "_jit.py",
    "linalg/_kernels.py",
    "physics/_kernels.py",
    "physics/bundles.py",
    "physics/dofs.py",
    "stepping/_kernels.py",
    "stepping/profile.py",
)


def fingerprint(package: Path = PACKAGE) -> str:
    """A hash of :data:`KERNEL_SOURCES` in ``package`` and of the numba version."""
    digest = hashlib.sha256(numba.__version__.encode())
    for name in KERNEL_SOURCES:
        digest.update(name.encode())
        digest.update((package / name).read_bytes())
    return digest.hexdigest()[:16]


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=path).close()
    except OSError:
        return False
    return True


def _prune_siblings(path: Path, prefix: str) -> None:
    """Remove the caches of older fingerprints beside ``path`` (best effort)."""
    for old in path.parent.glob(prefix + "*"):
        if old != path and old.is_dir():
            shutil.rmtree(old, ignore_errors=True)


def cache_dir(package: Path = PACKAGE) -> Path:
    """The cache directory of this package's kernels (see the module docstring)."""
    key = fingerprint(package)
    user_dir = os.environ.get("NUMBA_CACHE_DIR")
    if user_dir:
        return Path(user_dir) / f"drill_sim-{key}"
    for path in (package / "__pycache__" / f"numba-{key}",
                 Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "drill_sim" / f"numba-{key}"):
        if _writable(path):
            _prune_siblings(path, "numba-")
            return path
    return Path(tempfile.gettempdir()) / f"drill_sim-numba-{key}"


CACHE_DIR = str(cache_dir())


class PackageCacheLocator(UserProvidedCacheLocator):
    """numba's locator for :data:`CACHE_DIR`, keyed by a kernel file's place in the package.

    numba's own keys the directory by the file's absolute path, so a copy of the package (a
    colcon or pip install of the same sources, a container image) compiled everything again.
    Here the path inside the package names the directory (``linalg``, ``stepping``, ...), and
    the fingerprint in :data:`CACHE_DIR` plus numba's hash of each file's source decide what is
    valid: a cache built for these sources serves any copy of them.
    """

    def __init__(self, py_func: Any, py_file: str) -> None:
        super().__init__(py_func, py_file)
        place = Path(py_file).resolve().parent.relative_to(PACKAGE).parts
        self._cache_path = os.path.join(CACHE_DIR, *(place or ("package",)))

    @classmethod
    def from_function(cls, py_func: Any, py_file: str) -> Any:
        if not Path(py_file).resolve().is_relative_to(PACKAGE):
            return None
        return super().from_function(py_func, py_file)


_numba_settings: Any = numba_config  # numba's settings, set as module attributes at import (no stubs)
_OPTIONS: dict[str, Any] = {"cache": True, "nogil": True, "fastmath": False, "error_model": "numpy"}


def _compiled(**extra: Any) -> Callable[[Callable[..., Any]], Any]:
    jit = numba.njit(**_OPTIONS, **extra)

    def decorate(function: Callable[..., Any]) -> Any:
        previous = _numba_settings.CACHE_DIR, _numba_settings.CACHE_LOCATOR_CLASSES
        # both are read as each kernel is decorated
        _numba_settings.CACHE_DIR = CACHE_DIR
        _numba_settings.CACHE_LOCATOR_CLASSES = f"{__name__}.{PackageCacheLocator.__name__}"
        try:
            return jit(function)
        finally:
            _numba_settings.CACHE_DIR, _numba_settings.CACHE_LOCATOR_CLASSES = previous

    return decorate


kernel = _compiled()
# small per-point helpers, inlined into their loops (a call per contact point would cost more than its body)
inline_kernel = _compiled(inline="always")

__all__ = ["CACHE_DIR", "KERNEL_SOURCES", "PackageCacheLocator", "cache_dir", "fingerprint", "inline_kernel", "kernel"]
