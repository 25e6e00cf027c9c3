#!/usr/bin/env bash
# System libraries padl needs beyond PyPI: OSMesa for offscreen MuJoCo rendering.
set -euo pipefail
if ldconfig -p 2>/dev/null | grep -q 'libOSMesa\.so'; then
  exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "padl setup: install OSMesa (libOSMesa) for offscreen rendering, or set MUJOCO_GL=egl" >&2
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "padl setup: run 'apt-get install libosmesa6' as root for offscreen rendering" >&2
    exit 0
  fi
fi
echo "padl setup: installing libosmesa6 (offscreen OpenGL)" >&2
$SUDO apt-get update -qq
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq libosmesa6 >/dev/null
