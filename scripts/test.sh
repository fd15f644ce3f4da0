#!/usr/bin/env bash
# Run the test suite (installs what it needs into .venv first). Extra args go to pytest.
#
# Two pytest-xdist workers by default (SWARM_TEST_WORKERS=N to change, 0 for one process):
# whole files go to a worker (--dist loadfile), so a module's fixtures are built once, and
# every worker process has its own ROS domain (tests/conftest.py). When the whole suite runs
# (no arguments), the peer benchmarks' environment (bench/peers/.venv, needed by
# tests/bench/test_peers.py) is built in the background meanwhile; that test waits for the
# build. The 25 slowest tests are listed at the end; each setup step says how long it took.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
start=$(date +%s)
. "$ROOT/scripts/setup_env.sh"
echo "[test] environment ready in $(( $(date +%s) - start )) s" >&2
cd "$ROOT"
mkdir -p "$ROOT/.pytest_cache"
if [ "$#" -eq 0 ]; then        # the whole suite: it will need the peers' environment
    ( peers_start=$(date +%s)
      if bash "$ROOT/bench/peers/setup_peers_env.sh" > "$ROOT/.pytest_cache/peers_setup.log" 2>&1; then
          echo "[test] peers' environment ready in $(( $(date +%s) - peers_start )) s (background)" >&2
      else
          echo "[test] peers' environment build failed (background; the peers test builds it" \
               "again and reports why); see .pytest_cache/peers_setup.log" >&2
      fi ) &
fi
workers="${SWARM_TEST_WORKERS:-2}"
parallel=()
if [ "$workers" -gt 0 ]; then
    parallel=(-n "$workers" --dist loadfile)
fi
# `pytest` rather than `python -m pytest`: the latter puts the repository root on sys.path, where
# the ament package folders (e.g. policy_node/) shadow the installed packages as namespace packages.
status=0
pytest -q tests "${parallel[@]}" --durations=25 "$@" || status=$?
wait
echo "[test] suite finished in $(( $(date +%s) - start )) s in all (setup included), exit $status" >&2
exit "$status"
