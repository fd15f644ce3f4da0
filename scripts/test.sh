#!/usr/bin/env bash
# Run the test suite (installs what it needs into .venv first). Extra args go to pytest.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
. "$ROOT/scripts/setup_env.sh"
cd "$ROOT"
exec python -m pytest -q tests "$@"
