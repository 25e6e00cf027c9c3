#!/usr/bin/env bash
# System packages padl needs beyond PyPI (Debian): OSMesa for offscreen MuJoCo rendering,
# Chromium for the web viewer's end-to-end test (playwright drives the system browser).
set -euo pipefail
need=()
grep -q 'libOSMesa\.so' <(ldconfig -p 2>/dev/null) || need+=(libosmesa6)  # no pipe: with pipefail, grep -q's early exit fails it
command -v chromium >/dev/null 2>&1 || command -v chromium-browser >/dev/null 2>&1 || need+=(chromium)
if [ ${#need[@]} -eq 0 ]; then
  exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "padl setup: please install ${need[*]} (OSMesa for offscreen rendering, Chromium for the web-viewer test)" >&2
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "padl setup: run 'apt-get install ${need[*]}' as root" >&2
    exit 0
  fi
fi
echo "padl setup: installing ${need[*]}" >&2
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${need[@]}" >/dev/null
