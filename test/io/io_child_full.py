"""Child process for the full-disk tests: records under a file-size limit until it is hit, and on.

argv: bag path, file-size limit [bytes]. The parent starts it with SIGXFSZ ignored (so the
limit makes ``write`` fail with EFBIG, as a full disk fails with ENOSPC). Prints one
``FAILURE <message>`` line when the recorder reports the failure, then keeps writing for a
while (what a running rig does) and prints ``ALIVE <written> <dropped>`` before exiting 0.
"""

from __future__ import annotations

import resource
import sys
from pathlib import Path

sys.path[:0] = [str(Path(__file__).resolve().parent), str(Path(__file__).resolve().parents[1])]

from io_samples import make_outputs  # noqa: E402

from drill_sim.io import BagRecorder  # noqa: E402


def main() -> None:
    path, limit = sys.argv[1], int(sys.argv[2])
    reports: list[str] = []
    rec = BagRecorder(path, flush_interval_s=0.0, on_failure=reports.append)
    rec.open()
    resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))  # after the imports wrote their caches
    rec.write_config("mode: full\n")
    i = 0
    while not reports and i < 1_000_000:
        rec.write_outputs(make_outputs(i))
        i += 1
    print(f"FAILURE {reports[0] if reports else 'none'}", flush=True)
    for k in range(200):  # the rig runs on; the recorder only counts
        rec.write_outputs(make_outputs(i + k))
        rec.write_command("top_drive/speed_cmd", (i + k) * 0.01, 1.0)
    rec.flush()
    rec.close()
    print(f"ALIVE {i} {rec.dropped} {len(reports)}", flush=True)


if __name__ == "__main__":
    main()
