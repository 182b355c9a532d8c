"""The recording sink of a headless run: :class:`~drill_sim.stepping.run.Sink` onto a bag.

:func:`~drill_sim.stepping.run.run_headless` knows nothing of bags or topics; it reports the
config, each command change (by schedule channel) and each sample to a sink. This one writes
them to a :class:`~drill_sim.io.recorder.BagRecorder`: the config on ``drill_sim/config``,
each channel on its command topic, each sample on every output topic.
"""

from __future__ import annotations

from pathlib import Path

from drill_sim.config import Config, dump
from drill_sim.outputs import Outputs
from drill_sim.stepping.schedule import HOOK_LOAD, SPEED, TORQUE, WOB

from . import topics as t
from .errors import BagError
from .recorder import BagRecorder

#: The command topic each schedule channel is recorded on.
COMMAND_TOPICS: dict[str, t.Topic] = {
    SPEED: t.TOP_DRIVE_SPEED_CMD,
    TORQUE: t.TOP_DRIVE_TORQUE_CMD,
    HOOK_LOAD: t.HOOK_LOAD_CMD,
    WOB: t.WOB_CMD,
}


class BagSink:
    """Records a headless run into ``recorder`` (opened at the start, closed at the end)."""

    def __init__(self, recorder: BagRecorder) -> None:
        self.recorder = recorder

    @property
    def directory(self) -> Path:
        """The bag directory (what ``ros2 bag play`` and :func:`~drill_sim.io.reader.read_bag` take)."""
        return self.recorder.directory

    def start(self, config: Config, time: float) -> None:
        self.recorder.open()
        self.recorder.write_config(dump(config), time)

    def command(self, channel: str, time: float, value: float) -> None:
        self.recorder.write_command(COMMAND_TOPICS[channel], time, value)

    def config_changed(self, config: Config, time: float) -> None:
        """The config changed mid-run (a live client's parameter update): the whole of it again."""
        self.recorder.write_config(dump(config), time)

    def write(self, outputs: Outputs) -> None:
        self.recorder.write_outputs(outputs)
        if self.recorder.failure is not None:  # a headless run exists to be recorded: stop it (the bag is kept)
            raise BagError(f"at t = {outputs.time:.3f} s: {self.recorder.failure}")

    def close(self) -> None:
        self.recorder.close()
