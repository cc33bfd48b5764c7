#!/usr/bin/env bash
# Install volvis with its test tools, then run the whole test suite and the lint checks.
set -euo pipefail
cd "$(dirname "$0")/.."
bash tools/install.sh --test
python3 -m ruff check src tests benchmarks examples
lint-imports
export QT_QPA_PLATFORM=offscreen
set +e
python3 -m pytest "$@"
status=$?
set -e
# pytest exits 5 when it collected no tests: that is a failure here, not a pass.
[ "$status" -eq 5 ] && echo "volvis: no tests were collected" >&2
exit "$status"
