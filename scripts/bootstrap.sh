#!/usr/bin/env bash
# Install everything mjarm and its tests need on a fresh Debian machine with Python 3.11 (run as root):
# Debian's OSMesa (offline renders) and Chromium (the report's browser test), then mjarm itself with
# its test extras from PyPI (imageio-ffmpeg brings the ffmpeg mediapy writes mp4 with).
set -euo pipefail
cd "$(dirname "$0")/.."
need=()
dpkg -s libosmesa6 >/dev/null 2>&1 || need+=(libosmesa6)
command -v chromium >/dev/null 2>&1 || need+=(chromium)
if [ ${#need[@]} -gt 0 ]; then
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${need[@]}" >/dev/null
fi
python3 -m pip install -q --disable-pip-version-check -e ".[test]"
