#!/usr/bin/env bash
# Start trainer_node against a running graph (sim_node, policy nodes, an idle recorder_node).
# Arguments: the run's directory, one expert bag (or folder of bags), then ROS arguments, e.g.
#   bash scripts/run_trainer.sh /tmp/live_irl recordings/demos/navigation_expert \
#       -p task:=navigation -p num_robots:=5 -p rounds:=3
# Run it again with the same arguments to resume after the last finished round.
# To start the graph and the trainer together: bash scripts/run_graph.sh --train ... (docs/ros_graph.md).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ $# -lt 2 ]; then echo "usage: $0 <out_dir> <expert bag or folder> [ROS arguments...]" >&2; exit 2; fi
OUT="$1"; EXPERT="$(cd "$(dirname "$2")" && pwd)/$(basename "$2")"; shift 2
. "$ROOT/scripts/setup_env.sh"
exec trainer_node --ros-args -p "out_dir:=$OUT" -p "expert_bags:=[\"$EXPERT\"]" "$@"
