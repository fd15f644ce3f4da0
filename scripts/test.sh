#!/usr/bin/env bash
# Run the test suite (installs what it needs into .venv first). Extra args go to pytest.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$ROOT/scripts/setup_env.sh"
cd "$ROOT"
# `pytest` rather than `python -m pytest`: the latter puts the repository root on sys.path, where
# the ament package folders (e.g. policy_node/) shadow the installed packages as namespace packages.
exec pytest -q tests "$@"
