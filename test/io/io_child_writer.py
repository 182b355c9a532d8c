"""Child process for the signal tests: records samples until it is stopped.

argv: bag path, mode ("term": SIGTERM raises SystemExit and the bag is closed in finally, as
the CLI does; "kill": no handler, the parent sends SIGKILL).
Prints "READY <n>" once <n> samples are written and flushed.
"""

from __future__ import annotations

import signal
import sys
import time
from pathlib import Path

sys.path[:0] = [str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1])]

from io_samples import FLUSHED  # noqa: E402
from rigs import make_outputs  # noqa: E402

from drill_sim.io import BagRecorder  # noqa: E402



def _on_term(signum: int, frame: object) -> None:
    raise SystemExit(128 + signum)


def main() -> None:
    path, mode = sys.argv[1], sys.argv[2]
    if mode == "term":
        signal.signal(signal.SIGTERM, _on_term)
    rec = BagRecorder(path, flush_interval_s=0.05)
    rec.open()
    try:
        rec.write_config("mode: " + mode + "\n")
        i = 0
        for i in range(FLUSHED):
            rec.write_outputs(make_outputs(i))
        rec.flush()
        print(f"READY {FLUSHED}", flush=True)
        while True:  # keep going until killed
            i += 1
            rec.write_outputs(make_outputs(i))
            time.sleep(0.001)
    finally:
        rec.close()


if __name__ == "__main__":
    main()
