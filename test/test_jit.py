"""The kernels' cache: keyed on every file a kernel's machine code holds, not only its own.

numba alone keys a cached kernel on its own source file, so a change to a kernel it calls from
another file (the step inlines the wall contact) loaded stale machine code silently.
"""

from __future__ import annotations

import os
import shutil
from pathlib import Path

import pytest

from drill_sim import _jit


def _copy_of_the_package(tmp_path: Path) -> Path:
    package = tmp_path / "drill_sim"
    for name in _jit.KERNEL_SOURCES:
        (package / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(_jit.PACKAGE / name, package / name)
    (package / "cli").mkdir()
    (package / "cli" / "main.py").write_text("print('not a kernel')\n")
    return package


@pytest.mark.parametrize("edited", list(_jit.KERNEL_SOURCES))
def test_editing_any_kernel_source_changes_the_cache_directory(tmp_path: Path, edited: str) -> None:
    package = _copy_of_the_package(tmp_path)
    before = _jit.fingerprint(package)
    with (package / edited).open("a") as f:
        f.write("\n# an edit\n")
    assert _jit.fingerprint(package) != before


def test_other_files_leave_the_cache_alone(tmp_path: Path) -> None:
    package = _copy_of_the_package(tmp_path)
    before = _jit.fingerprint(package)
    (package / "cli" / "main.py").write_text("print('edited')\n")
    assert _jit.fingerprint(package) == before


def test_the_cache_goes_under_numba_cache_dir_when_set_and_old_fingerprints_are_pruned(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    package = _copy_of_the_package(tmp_path)
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba"))
    assert _jit.cache_dir(package) == tmp_path / "numba" / f"drill_sim-{_jit.fingerprint(package)}"
    monkeypatch.delenv("NUMBA_CACHE_DIR")
    stale = package / "__pycache__" / "numba-0123456789abcdef"
    stale.mkdir(parents=True)
    fresh = _jit.cache_dir(package)
    assert fresh == package / "__pycache__" / f"numba-{_jit.fingerprint(package)}" and fresh.is_dir()
    assert not stale.exists()


def test_an_unwritable_package_caches_in_the_user_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    package = _copy_of_the_package(tmp_path)
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "home-cache"))
    (package / "__pycache__").write_text("a file where the directory would go")  # cannot be created
    assert _jit.cache_dir(package) == tmp_path / "home-cache" / "drill_sim" / f"numba-{_jit.fingerprint(package)}"


def test_the_kernels_cache_in_that_directory_and_numbas_own_setting_is_left_alone() -> None:
    import numba

    from drill_sim.stepping import _kernels

    assert _kernels.hht_step.stats.cache_path.startswith(_jit.CACHE_DIR)
    assert numba.config.CACHE_DIR != _jit.CACHE_DIR


@pytest.mark.slow
def test_a_copy_of_the_package_loads_the_kernels_compiled_for_its_sources(tmp_path: Path) -> None:
    """A colcon or pip install of the same sources must not compile again (PackageCacheLocator)."""
    import subprocess
    import sys

    from drill_sim.stepping import _kernels

    probe = ("from drill_sim.stepping import _kernels; from drill_sim import config; "
             "from drill_sim.stepping.simulator import Simulator; "
             "Simulator(config.load(None, ['sections.0.length=200'])).advance(0.01); "
             "print(len(_kernels.advance_steps.stats.cache_hits), len(_kernels.advance_steps.stats.cache_misses))")
    subprocess.run([sys.executable, "-c", probe], check=True, capture_output=True)  # the original's cache is filled
    assert Path(_kernels.advance_steps.stats.cache_path).is_relative_to(_jit.CACHE_DIR)
    copy = tmp_path / "site" / "drill_sim"
    shutil.copytree(_jit.PACKAGE, copy, ignore=shutil.ignore_patterns("*.pyc"))
    assert _jit.fingerprint(copy) == _jit.fingerprint()
    # the cache comes along inside the package, or is shared outside it (NUMBA_CACHE_DIR, the user cache)
    out = subprocess.run([sys.executable, "-c", probe + "; print(_kernels.__file__)"], cwd=tmp_path,
                         env=dict(os.environ, PYTHONPATH=str(copy.parent)), check=True, capture_output=True,
                         text=True, timeout=120).stdout.split()
    assert Path(out[2]).is_relative_to(copy), out
    assert out[:2] == ["1", "0"], "the copy compiled its step kernel instead of loading it"
