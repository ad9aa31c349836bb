#!/usr/bin/env bash
# Install the one system library the Python stack needs (open3d imports libusb-1.0).
set -euo pipefail
if ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0'; then exit 0; fi
if dpkg -s libusb-1.0-0 >/dev/null 2>&1; then exit 0; fi
echo "installing libusb-1.0-0 (needed by open3d)..." >&2
if [ "$(id -u)" = 0 ]; then
  (apt-get install -y -qq libusb-1.0-0 >/dev/null 2>&1 || { apt-get update -qq >/dev/null && apt-get install -y -qq libusb-1.0-0 >/dev/null; })
elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
  (sudo apt-get install -y -qq libusb-1.0-0 >/dev/null 2>&1 || { sudo apt-get update -qq >/dev/null && sudo apt-get install -y -qq libusb-1.0-0 >/dev/null; })
else
  echo "error: open3d needs the system package libusb-1.0-0; install it as root: apt-get install libusb-1.0-0" >&2
  exit 1
fi
