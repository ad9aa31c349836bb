#!/usr/bin/env bash
# System packages the Python stack needs: libusb-1.0-0 (open3d imports it) and graphviz
# (`polar bt show --out tree.png` renders with its `dot` program).
set -euo pipefail
need=()
ldconfig -p 2>/dev/null | grep -q 'libusb-1.0.so.0' || dpkg -s libusb-1.0-0 >/dev/null 2>&1 || need+=(libusb-1.0-0)
command -v dot >/dev/null 2>&1 || need+=(graphviz)
[ ${#need[@]} -eq 0 ] && exit 0
echo "installing ${need[*]}..." >&2
install() { "$@" apt-get install -y -qq "${need[@]}" >/dev/null 2>&1 || { "$@" apt-get update -qq >/dev/null && "$@" apt-get install -y -qq "${need[@]}" >/dev/null; }; }
if [ "$(id -u)" = 0 ]; then
  install
elif command -v sudo >/dev/null 2>&1 && sudo -n true 2>/dev/null; then
  install sudo
else
  echo "error: please install the system packages: apt-get install ${need[*]}" >&2
  echo "       (libusb-1.0-0 is needed by open3d; graphviz only for PNG trees)" >&2
  # open3d cannot import without libusb; graphviz alone is optional
  case " ${need[*]} " in *" libusb-1.0-0 "*) exit 1 ;; esac
fi
