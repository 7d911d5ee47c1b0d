#!/usr/bin/env bash
# The test command of the README: sets the project up if needed (./setup.sh), then runs the
# whole suite (unit, property and topic-level integration tests). Extra arguments go to pytest.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
"$ROOT/setup.sh"
# shellcheck disable=SC1091
. "$ROOT/env.sh"
cd "$ROOT"
exec python -m pytest "$@"
