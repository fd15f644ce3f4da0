#!/usr/bin/env bash
# Start sim_node alone. Arguments are ROS arguments, e.g.
#   bash scripts/run_sim.sh -p task:=navigation -p mode:=realtime -p num_robots:=5
# Lockstep (the default) waits for a policy node per robot before the first step and logs what
# it waits for; use -p mode:=realtime for clients that do not answer every observation.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$ROOT/scripts/setup_env.sh"
exec sim_node --ros-args "$@"
