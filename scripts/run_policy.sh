#!/usr/bin/env bash
# Start one policy_node for robot <index>; further arguments are ROS arguments, e.g.
#   bash scripts/run_policy.sh 3 -p actor_path:=recordings/experts/searching   (task from the actor file)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ $# -lt 1 ]; then echo "usage: $0 <robot index> [ROS arguments...]" >&2; exit 2; fi
INDEX="$1"; shift
case "$INDEX" in ''|*[!0-9]*) echo "run_policy.sh: robot index must be a number, got '$INDEX'" >&2; exit 2;; esac
. "$ROOT/scripts/setup_env.sh"
exec policy_node --ros-args -r "__ns:=/epuck_${INDEX}" "$@"
