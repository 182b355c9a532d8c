#!/usr/bin/env bash
# Build drill_sim and drill_sim_msgs with colcon from this checkout, using a Python venv whose
# ROS 2 comes from the PyPI wheels (ros-rclpy, ros-std-msgs, ...) as the ROS underlay.
#
#   usage: scripts/colcon_build.sh [VENV] [COLCON BUILD ARGS...]   (default VENV: .venv beside this repo)
#   e.g.   scripts/colcon_build.sh .venv --event-handlers console_direct+
#
# It runs `colcon build --paths . msg_defs` in the repository root (build/, install/, log/ go
# there). A venv has no setup.bash to source, so without this script CMake finds the generators
# but not their type supports and the build stops with "No 'rosidl_typesupport_c' found": the
# rosidl CMake code looks type supports up in the ament index, i.e. in $AMENT_PREFIX_PATH,
# which nothing has set. This script points AMENT_PREFIX_PATH and CMAKE_PREFIX_PATH at the venv
# (in front of whatever they hold), puts VENV/bin first on PATH and sets VIRTUAL_ENV, so that
# CMake's FindPython picks the venv's interpreter.
#
# Needs: VENV/bin/colcon (pip install colcon-common-extensions, in drill_sim's `test` extra) and
# the interface build tools that scripts/install_msgs.sh installs into the venv (run it first).
# Afterwards: source install/setup.bash (or set AMENT_PREFIX_PATH to install/drill_sim,
# install/drill_sim_msgs and the venv) and `ros2 run drill_sim sim_node` / install/drill_sim/lib/drill_sim/sim_node.
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ $# -gt 0 && "$1" != -* ]]; then
    VENV_ARG="$1"
    shift
else
    VENV_ARG="$ROOT/.venv"
fi
[[ -d "$VENV_ARG" ]] || { echo "colcon_build: no venv at $VENV_ARG (python3 -m venv .venv && .venv/bin/pip install -e '.[test]')" >&2; exit 2; }
VENV="$(cd "$VENV_ARG" && pwd)"
[[ -x "$VENV/bin/python" ]] || { echo "colcon_build: $VENV is not a venv (no bin/python)" >&2; exit 2; }
[[ -x "$VENV/bin/colcon" ]] || { echo "colcon_build: no colcon in $VENV (VENV/bin/pip install colcon-common-extensions)" >&2; exit 2; }
[[ -d "$VENV/share/rosidl_default_generators" ]] \
    || { echo "colcon_build: no rosidl_default_generators in $VENV (run scripts/install_msgs.sh $VENV first)" >&2; exit 2; }

export VIRTUAL_ENV="$VENV"
export PATH="$VENV/bin:$PATH"
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export CMAKE_PREFIX_PATH="$VENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"

cd "$ROOT"
exec "$VENV/bin/colcon" build --paths . msg_defs "$@"
