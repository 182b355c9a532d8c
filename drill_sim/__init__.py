"""drill_sim: real-time finite-element drillstring simulator.

The names a user needs, importable from the package itself (each loads on first use, so
``import drill_sim`` costs no numba or ROS import)::

    from drill_sim import Simulator, load_config

    sim = Simulator(load_config("config/default.yaml", ["top_drive.initial_speed_cmd=6"]))
    sim.advance(1.0)
    print(sim.outputs().bit_rpm)

| layer | package | holds |
| --- | --- | --- |
| bottom | :mod:`.config`, :mod:`.outputs`, :mod:`.errors`, :mod:`.units`, :mod:`.linalg` | the rig's parameters, the output sample, errors, unit factors, band matrices |
| physics | :mod:`.physics` | sections, Timoshenko elements, the assembled model, statics, modes, the numba kernels |
| stepping | :mod:`.stepping` | :class:`Simulator`, schedules, the headless loop and its :class:`Sink`, the watchdog, real-time pacing |
| io, analysis, controllers | :mod:`.io`, :mod:`.analysis`, :mod:`.controllers` | bags (record, read, repair); metrics and reports; reference controllers |
| applications | :mod:`.playback`, :mod:`.cil` | export, replay timing and re-simulation of bags; controller-in-the-loop scenarios and scores |
| edges | :mod:`.ros`, :mod:`.cli` | the ROS 2 nodes (the only rclpy imports); the ``drill-sim`` command |

Each layer imports only from the layers above it in this table.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from drill_sim._lazy import lazy_exports

if TYPE_CHECKING:
    from drill_sim.config import Config
    from drill_sim.config import load as load_config
    from drill_sim.errors import CommandError, ConfigError, DrillSimError, ScheduleError, SolverError, StaticsError
    from drill_sim.io.errors import BagError
    from drill_sim.io.reader import read_bag
    from drill_sim.io.recorder import BagRecorder
    from drill_sim.io.sink import BagSink
    from drill_sim.outputs import BitRegime, LateralStations, Outputs
    from drill_sim.physics.modal import modal_analysis
    from drill_sim.stepping.run import RunResult, Samples, Sink, run_headless
    from drill_sim.stepping.schedule import Schedule
    from drill_sim.stepping.simulator import Simulator

__all__ = [
    "BagError",
    "BagRecorder",
    "BagSink",
    "BitRegime",
    "CommandError",
    "Config",
    "ConfigError",
    "DrillSimError",
    "LateralStations",
    "Outputs",
    "RunResult",
    "Samples",
    "Schedule",
    "ScheduleError",
    "Simulator",
    "Sink",
    "SolverError",
    "StaticsError",
    "load_config",
    "modal_analysis",
    "read_bag",
    "run_headless",
]

__getattr__, __dir__ = lazy_exports(__name__, {
    "BagError": ".io.errors",
    "BagRecorder": ".io.recorder",
    "BagSink": ".io.sink",
    "BitRegime": ".outputs",
    "CommandError": ".errors",
    "Config": ".config",
    "ConfigError": ".errors",
    "DrillSimError": ".errors",
    "LateralStations": ".outputs",
    "Outputs": ".outputs",
    "RunResult": ".stepping.run",
    "Samples": ".stepping.run",
    "Schedule": ".stepping.schedule",
    "ScheduleError": ".errors",
    "Simulator": ".stepping.simulator",
    "Sink": ".stepping.run",
    "SolverError": ".errors",
    "StaticsError": ".errors",
    "load_config": ".config:load",
    "modal_analysis": ".physics.modal",
    "read_bag": ".io.reader",
    "run_headless": ".stepping.run",
})
