#!/usr/bin/env bash
# Build ros_ws/ with colcon from the project venv. Afterwards every entry point is an
# executable at ros_ws/install/<pkg>/lib/<pkg>/<name>, the path `ros2 run <pkg> <name>` uses,
# and `. ros_ws/install/setup.bash` gives the overlay.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$ROOT/scripts/setup_env.sh"
cd "$ROOT/ros_ws"
colcon build --base-paths src --event-handlers console_direct- "$@"
