#!/usr/bin/env bash
# The whole check of a checkout, as CI runs it (.ci/run) and as the README says:
#   make the venv, install drill_sim with its test extra, build the ROS 2 interface package,
#   lint (ruff), type-check (mypy), run every test (pytest).
#
#   usage: scripts/test.sh [PYTEST ARGS...]    e.g. scripts/test.sh -m "not slow and not ros"
#
# Idempotent: an existing .venv is reused, and install_msgs.sh skips an up-to-date build.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."

python3 -m venv .venv
.venv/bin/pip install -q -e '.[test]'
bash scripts/install_msgs.sh .venv
.venv/bin/ruff check .
.venv/bin/mypy
.venv/bin/python -m pytest -q "$@"
