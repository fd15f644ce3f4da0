#!/usr/bin/env bash
# The graph split over network namespaces of this machine, as over hosts (robot host: sim_node;
# policy host: the policy nodes; workstation: launcher, recorder, trainer, discovery server),
# joined by veth pairs and a bridge. Needs root. Options of netns_graph.py first, then `--` and
# the launcher's (launch_graph.py) options, e.g.
#   sudo bash scripts/run_netns_graph.sh --discovery server -- --task navigation --episodes 2 --record /tmp/bag
# Ctrl-C stops every node and removes the namespaces and the bridge (docs/ros_graph.md, "Across hosts").
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$ROOT/scripts/setup_env.sh"
exec python "$ROOT/ros_ws/scripts/netns_graph.py" "$@"
