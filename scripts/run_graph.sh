#!/usr/bin/env bash
# Start the whole graph (sim_node, one policy_node per robot, optionally the recorder), wait
# for discovery, run; Ctrl-C stops every node cleanly. Arguments go to launch_graph.py, e.g.
#   bash scripts/run_graph.sh --task navigation --episodes 2 --record /tmp/nav_bag
# Add --install-base ros_ws/install to run the nodes from the colcon overlay.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$ROOT/scripts/setup_env.sh"
exec python "$ROOT/ros_ws/scripts/launch_graph.py" "$@"
