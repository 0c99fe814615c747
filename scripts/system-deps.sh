#!/bin/sh
# System (Debian) packages the tests need. Idempotent: installs only what is
# missing, runs `apt-get update` only when something must be installed, and does
# nothing when not root or without apt-get.
#   slurm-wlm, munge: the single-node SLURM cluster of tests/test_slurm.py
#   mesa-vulkan-drivers, libvulkan1: software Vulkan for the headless Rerun viewer
#     (tests/test_viewer.py)
#   libudunits2-0: the UDUNITS-2 C library that cfunits loads (tests/test_cf.py)
set -eu

PACKAGES="slurm-wlm munge mesa-vulkan-drivers libvulkan1 libudunits2-0"

if [ "$(id -u)" != 0 ] || ! command -v apt-get >/dev/null 2>&1; then
    echo "system-deps: not root or no apt-get; skipping ($PACKAGES)" >&2
    exit 0
fi

missing=""
for p in $PACKAGES; do
    if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
        missing="$missing $p"
    fi
done

if [ -n "$missing" ]; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update
    # shellcheck disable=SC2086
    apt-get install -y --no-install-recommends $missing
fi
