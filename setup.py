"""Packaging for drill_sim: works with plain pip and with colcon (ament_python).

The ROS interface definitions live once, in ``msg_defs/{msg,srv}`` (the ``drill_sim_msgs``
interface package that colcon builds), and the stock configs in ``config/``. Two copies
are installed from there so every way of installing can find them:

* ``data_files`` put them under ``<prefix>/share/drill_sim/`` (the ament layout);
* ``build_py`` below copies them into the package as ``drill_sim/_share/{msg,srv,config}``
  so a wheel carries them as package data (found with ``importlib.resources``).

An editable install (``pip install -e .``) copies nothing: the code runs from the source
checkout and ``drill_sim.io.resources`` finds ``msg_defs/msg`` beside the package.
"""

from __future__ import annotations

import shutil
from glob import glob
from pathlib import Path

from setuptools import find_packages, setup
from setuptools.command.build_py import build_py

PACKAGE = "drill_sim"
HERE = Path(__file__).resolve().parent
SHARED = {"msg": "msg_defs/msg/*.msg", "srv": "msg_defs/srv/*.srv", "config": "config/*.yaml"}


class BuildPyWithShare(build_py):
    """Copy the .msg files and configs into the built package (wheel / colcon install)."""

    def run(self) -> None:
        super().run()
        if getattr(self, "editable_mode", False):
            return  # editable: read from the checkout instead
        for sub, pattern in SHARED.items():
            dest = Path(self.build_lib) / PACKAGE / "_share" / sub
            dest.mkdir(parents=True, exist_ok=True)
            for src in sorted(HERE.glob(pattern)):
                shutil.copy2(src, dest / src.name)


setup(
    name=PACKAGE,
    version="0.1.0",
    description="Real-time finite-element drillstring simulator (MCAP recording, ROS 2 node)",
    python_requires=">=3.11",
    packages=find_packages(exclude=["test", "test.*"]),
    package_data={PACKAGE: ["py.typed"]},  # PEP 561: the package ships its type hints
    cmdclass={"build_py": BuildPyWithShare},
    data_files=[
        ("share/ament_index/resource_index/packages", [f"resource/{PACKAGE}"]),
        (f"share/{PACKAGE}", ["package.xml"]),
        (f"share/{PACKAGE}/config", sorted(glob("config/*.yaml"))),
        (f"share/{PACKAGE}/msg_defs/msg", sorted(glob("msg_defs/msg/*.msg"))),
        (f"share/{PACKAGE}/msg_defs/srv", sorted(glob("msg_defs/srv/*.srv"))),
        (f"share/{PACKAGE}/launch", sorted(glob("launch/*.launch.py"))),
        (f"share/{PACKAGE}/layouts", sorted(glob("layouts/*"))),  # Foxglove / PlotJuggler layouts
        (f"share/{PACKAGE}/docs", sorted(glob("docs/*.md"))),  # the model and its references
    ],
    install_requires=[
        "numpy",
        "scipy",
        "numba>=0.68",  # drill_sim._jit: its cache locator setting (CACHE_LOCATOR_CLASSES)
        "pyyaml",
        "pydantic>=2",
        "mcap",
        "rosbags",
        "tqdm",
        "matplotlib",  # drill-sim analyze --plot/--report, sweep --plot (Agg backend, no display)
        "lasio",  # drill-sim bag export --las (pure Python)
        "dask[distributed]",  # drill-sim sweep: LocalCluster or any running Dask scheduler
        "bokeh>=3.1",  # the Dask dashboard a sweep links to
        "pyarrow",  # the sweep's results.parquet (and drill-sim bag export --parquet)
        "foxglove-sdk>=0.30",  # live Foxglove WebSocket server (drill-sim run --live, sim_node foxglove_port)
        "ros-rclpy[fastrtps]",
        "ros-std-msgs",
        "ros-std-srvs",  # std_srvs/srv/Trigger (~/reset)
        "ros-geometry-msgs",
        "ros-diagnostic-msgs",
        "ros-rosgraph-msgs",
        "ros-builtin-interfaces",
    ],
    extras_require={
        # hypothesis: hostile inputs; colcon: test_colcon_build; ruff, mypy, pytest-xdist:
        # scripts/test.sh; websockets: test/foxglove_client.py, a real client of the live server
        "test": ["pytest", "pytest-xdist", "hypothesis", "colcon-common-extensions", "ruff", "mypy", "types-PyYAML", "websockets"],
        "export": [],  # kept for old install lines: pyarrow (bag export --parquet) is now a dependency
    },
    zip_safe=False,
    maintainer="drill_sim developers",
    maintainer_email="dev@example.com",
    license="MIT",
    entry_points={
        "console_scripts": [
            "drill-sim = drill_sim.cli.main:main",
            "sim_node = drill_sim.ros.sim_node:main",
            "stiff_pi = drill_sim.ros.controller_node:main_stiff_pi",
            "soft_torque = drill_sim.ros.controller_node:main_soft_torque",
            "soft_speed = drill_sim.ros.controller_node:main_soft_speed",
            "ztorque = drill_sim.ros.controller_node:main_ztorque",
        ],
        # the cil_run fixture for any pytest run in an environment with drill_sim installed; the
        # name is the module's, so `-p drill_sim.testing` (pyproject addopts) loads it only once
        "pytest11": ["drill_sim.testing = drill_sim.testing"],
    },
)
