#!/usr/bin/env bash
# The whole check of a checkout, as CI runs it (.ci/run) and as the README says:
#   make the venv, install drill_sim with its test extra, build the ROS 2 interface package,
#   compile the kernels (drill-sim warmup, beside lint and type-check), lint (ruff), type-check
#   (mypy), run every test (pytest).
#
#   usage: scripts/test.sh [PYTEST ARGS...]    e.g. scripts/test.sh -m "not slow and not ros"
#
# Idempotent: an existing .venv is reused, and install_msgs.sh skips an up-to-date build.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

python3 -m venv .venv
.venv/bin/pip install -q -e '.[test]'
bash scripts/install_msgs.sh .venv
# compile the kernels on the second core while lint and type-check run (about a minute from a
# fresh clone, which the first test to step a rig would otherwise wait for)
.venv/bin/drill-sim warmup > .venv/warmup.log 2>&1 &
warmup=$!
.venv/bin/ruff check .
.venv/bin/mypy
wait "$warmup" || { echo "drill-sim warmup failed:" >&2; cat .venv/warmup.log >&2; exit 1; }
# -n auto: one pytest-xdist worker per core; the ROS tests stay together on one of them
# (test/conftest.py). Pass -n 0 to run in one process.
.venv/bin/python -m pytest -q -n auto --dist loadgroup "$@"
