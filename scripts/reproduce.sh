#!/usr/bin/env bash
# The main job (README): set up, then reproduce every registered experiment into report/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/bootstrap.sh
export MUJOCO_GL=osmesa PYOPENGL_PLATFORM=osmesa
mjarm reproduce --out report "$@"
