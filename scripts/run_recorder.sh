#!/usr/bin/env bash
# Start the recorder into a new bag directory; further arguments are ROS arguments, e.g.
#   bash scripts/run_recorder.sh /tmp/my_bag -p num_robots:=5
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [ $# -lt 1 ]; then echo "usage: $0 <bag directory> [ROS arguments...]" >&2; exit 2; fi
OUT="$1"; shift
. "$ROOT/scripts/setup_env.sh"
exec recorder_node --ros-args -p "output_path:=$OUT" -p autostart:=true "$@"
