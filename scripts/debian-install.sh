#!/usr/bin/env bash
# The Docker image's install steps, in one place. Runs as root inside Debian trixie:
# called by the Dockerfile and by scripts/check-trixie (in a debootstrap'd root).
#
#   scripts/debian-install.sh [SRC_DIR]                 Debian packages, then fem_granular from SRC_DIR
#   scripts/debian-install.sh --debian-only             Debian packages only (check-trixie runs the
#                                                       project in place with PYTHONPATH)
#   scripts/debian-install.sh --package-only [SRC_DIR]  fem_granular only (Debian packages already there)
#   scripts/debian-install.sh --print-packages          print the Debian package list and exit
#
# SRC_DIR defaults to the directory above this script.
set -euo pipefail

# Everything the image needs from Debian. dolfinx 0.9.0 in trixie; gcc comes with it (FFCx's JIT needs it).
# Pin e.g. python3-dolfinx-real=1:0.9.0-7 here if the exact build matters.
# libopenblas0-serial: without it libblas.so.3 is the reference BLAS, and MUMPS's dense kernels
# run ~2x slower; serial, so mpirun's ranks do not each start a thread pool.
DEBIAN_PKGS="python3-dolfinx-real python3-gmsh python3-meshio python3-h5py python3-yaml python3-pytest
python3-pytest-xdist python3-hypothesis python3-pydantic python3-scipy python3-matplotlib mpi-default-bin python3-pip python3-setuptools
libopenblas0-serial"

usage() { awk 'NR > 1 && /^#/ { sub(/^# ?/, ""); print; next } NR > 1 { exit }' "$0"; }

debian=1 package=1 src=""
while [ $# -gt 0 ]; do
    case "$1" in
        --debian-only) package=0 ;;
        --package-only) debian=0 ;;
        --print-packages) echo "${DEBIAN_PKGS//$'\n'/ }"; exit 0 ;;
        -h|--help) usage; exit 0 ;;
        -*) echo "debian-install.sh: unknown option $1" >&2; usage >&2; exit 2 ;;
        *) [ -z "$src" ] || { echo "debian-install.sh: only one SRC_DIR" >&2; exit 2; }; src="$1" ;;
    esac
    shift
done
if [ "$debian" = 0 ] && [ "$package" = 0 ]; then
    echo "debian-install.sh: --debian-only and --package-only exclude each other" >&2; exit 2
fi
if [ "$(id -u)" != 0 ]; then
    echo "debian-install.sh: must run as root (inside the image or the chroot)" >&2; exit 1
fi
src="${src:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}"

if [ "$debian" = 1 ]; then
    export DEBIAN_FRONTEND=noninteractive
    apt-get update
    # shellcheck disable=SC2086  # word splitting of the list is intended
    apt-get install -y --no-install-recommends $DEBIAN_PKGS
    apt-get clean
    rm -rf /var/lib/apt/lists/*
fi

if [ "$package" = 1 ]; then
    if [ ! -f "$src/pyproject.toml" ]; then
        echo "debian-install.sh: no pyproject.toml in $src" >&2; exit 1
    fi
    # Pure Python; numpy, pyyaml and pydantic come from Debian, so nothing is fetched from PyPI.
    python3 -m pip install --break-system-packages --no-deps --no-build-isolation \
        --no-cache-dir --root-user-action=ignore --disable-pip-version-check "$src"
    command -v fem-granular >/dev/null || { echo "debian-install.sh: fem-granular not on PATH after install" >&2; exit 1; }
fi
