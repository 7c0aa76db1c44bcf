#!/usr/bin/env bash
# The test command (README, .ci/run): set up, then the fast suite (the long reproduction runs are
# marked `slow`; run them with `python3 -m pytest -m slow`), spread over the machine's cores by
# pytest-xdist (`-n auto`; pass `-n 0` to run in one process).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/bootstrap.sh
export MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa
python3 -m pytest -m "not slow" -q -p no:cacheprovider --timeout=900 -n auto "$@"
