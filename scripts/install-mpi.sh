#!/usr/bin/env bash
# Installs what the `mpi` feature of sph-core needs to build and run, from Debian's packages:
#   libopenmpi-dev  the MPI headers and libraries, and the `mpicc` wrapper that the `mpi`
#                   crate's build script asks for the compile and link flags
#   openmpi-bin     `mpirun`, to start the ranks
#   libclang-dev    bindgen (in the `mpi` crate's build) reads the MPI headers through libclang
#   pkg-config      the build script's fallback when `mpicc` gives no flags
# Idempotent: packages already installed are left alone, and the package lists are refreshed
# only when something is missing. Needs root (CI runs as root) when anything is missing.
set -euo pipefail

packages=(libopenmpi-dev openmpi-bin libclang-dev pkg-config)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q '^install ok installed$'; then
    missing+=("$p")
  fi
done

if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-mpi: already installed: ${packages[*]}"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "install-mpi: missing ${missing[*]}; run as root (or: sudo $0)" >&2
  exit 1
fi

echo "install-mpi: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -q
apt-get install -y -q --no-install-recommends "${missing[@]}"
