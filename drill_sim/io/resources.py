"""Where the shipped data files (.msg definitions, stock configs) are on this install.

The .msg files live once, in ``msg_defs/msg`` of the source tree (the ``drill_sim_msgs``
interface package). Depending on how drill_sim was installed they are found at one of:

1. ``$DRILL_SIM_MSG_DIR`` / ``$DRILL_SIM_SRV_DIR`` / ``$DRILL_SIM_CONFIG_DIR`` (explicit override);
2. package data ``drill_sim/_share/{msg,srv,config}`` (wheel or colcon install: ``setup.py``'s
   ``build_py`` copies them there);
3. ``<checkout>/msg_defs/{msg,srv}`` and ``<checkout>/config`` beside the package (source
   tree, ``pip install -e``);
4. ``<sys.prefix>/share/drill_sim/{msg_defs/msg,msg_defs/srv,config}`` (ament ``data_files``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

from drill_sim.errors import InstallError

_PACKAGE_DIR = Path(__file__).resolve().parent.parent  # .../drill_sim


def _first_dir(env: str, candidates: list[Path], pattern: str, what: str) -> Path:
    override = os.environ.get(env)
    if override:
        path = Path(override)
        if not path.is_dir():
            raise InstallError(f"${env} = {override} is not a directory")
        return path
    for path in candidates:
        if path.is_dir() and any(path.glob(pattern)):
            return path
    tried = ", ".join(str(p) for p in candidates)
    raise InstallError(f"cannot find the {what} (tried {tried}); set ${env}")


def _interface_dir(kind: str) -> Path:
    """Where the drill_sim_msgs ``.msg`` or ``.srv`` files (``kind``) are on this install."""
    return _first_dir(
        f"DRILL_SIM_{kind.upper()}_DIR",
        [
            _PACKAGE_DIR / "_share" / kind,
            _PACKAGE_DIR.parent / "msg_defs" / kind,
            Path(sys.prefix) / "share" / "drill_sim" / "msg_defs" / kind,
        ],
        f"*.{kind}",
        f"drill_sim_msgs .{kind} files",
    )


def msg_dir() -> Path:
    """Directory holding ``DrillState.msg`` and the other drill_sim_msgs definitions."""
    return _interface_dir("msg")


def srv_dir() -> Path:
    """Directory holding ``Step.srv`` (the drill_sim_msgs service definitions)."""
    return _interface_dir("srv")


def config_dir() -> Path:
    """Directory holding the stock ``*.yaml`` run configurations."""
    return _first_dir(
        "DRILL_SIM_CONFIG_DIR",
        [
            _PACKAGE_DIR / "_share" / "config",
            _PACKAGE_DIR.parent / "config",
            Path(sys.prefix) / "share" / "drill_sim" / "config",
        ],
        "*.yaml",
        "stock config files",
    )
