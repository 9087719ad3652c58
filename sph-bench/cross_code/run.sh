#!/usr/bin/env bash
# Cross-code benchmark: the 3D Taylor bar (in.taylor_bar, taylor-bar-3d.toml) in LAMMPS MACHDYN
# (smd/tlsph, smd/ulsph) and in this project, single core, interleaved, user CPU time.
# Not part of CI (it installs LAMMPS from PyPI and runs for about 15 minutes).
#
#   sph-bench/cross_code/run.sh [bench.py options]    e.g. --repeats 5 --core 1
#
# Makes sph-bench/cross_code/.venv (git-ignored) with the PyPI wheel lammps[mpi] (the wheel
# links MPICH's libmpi.so.12, which the mpich wheel provides), checks that it has MACHDYN,
# builds the release sph-verify, then runs bench.py (see its --help) at raised priority in its
# own autogroup when permitted (setsid; echo -19 > /proc/self/autogroup; nice -n -19), else at
# normal priority with a warning. Environment: PYTHON (default python3), LAMMPS_SPEC (default
# lammps[mpi]==2025.7.22.*), CARGO_BUILD_JOBS (default 1), NO_PRIORITY=1 to skip the priority.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
venv="$here/.venv"
python="${PYTHON:-python3}"
spec="${LAMMPS_SPEC:-lammps[mpi]==2025.7.22.*}"

die() { echo "run.sh: error: $*" >&2; exit 1; }

command -v "$python" >/dev/null || die "$python not found"
command -v taskset >/dev/null || die "taskset not found (util-linux)"
command -v cargo >/dev/null || die "cargo not found"

if [ ! -x "$venv/bin/python" ]; then
  echo "== creating $venv"
  "$python" -m venv "$venv" || die "python -m venv failed"
fi
if ! "$venv/bin/python" -c 'import lammps' 2>/dev/null; then
  echo "== pip install $spec"
  "$venv/bin/pip" install --quiet "$spec" || die "pip install $spec failed"
fi

echo "== checking the LAMMPS wheel for MACHDYN"
"$venv/bin/python" - <<'PY' || die "the LAMMPS wheel cannot run the benchmark (see above)"
import os, sys
from importlib import metadata
try:
    mpi = [p for p in metadata.files("mpich") if "libmpi.so" in str(p)][0].locate().parent
except Exception as e:
    sys.exit(f"mpich wheel not found ({e}): install lammps[mpi]")
import ctypes
ctypes.CDLL(os.path.join(mpi, "libmpi.so.12"), mode=ctypes.RTLD_GLOBAL)
import lammps
lmp = lammps.lammps(cmdargs=["-log", "none", "-screen", "none", "-nocite"])
print(f"LAMMPS {lmp.version()} from {os.path.dirname(lammps.__file__)}")
if not lmp.has_package("MACHDYN"):
    sys.exit(f"this LAMMPS build has no MACHDYN package; installed: {' '.join(lmp.installed_packages)}")
for style in ("smd/tlsph", "smd/ulsph"):
    if not lmp.has_style("pair", style):
        sys.exit(f"pair style {style} missing")
print("MACHDYN present: pair styles smd/tlsph, smd/ulsph")
lmp.close()
PY

echo "== cargo build --release -p sph-verify"
(cd "$repo" && CARGO_BUILD_JOBS="${CARGO_BUILD_JOBS:-1}" cargo build --release -p sph-verify) \
  || die "cargo build failed"

bench=("$venv/bin/python" "$here/bench.py" --sph-verify "$repo/target/release/sph-verify" "$@")
if [ "${NO_PRIORITY:-0}" != 1 ] && setsid bash -c 'echo -19 > /proc/self/autogroup' 2>/dev/null; then
  echo "== bench.py at nice -19 in its own autogroup"
  exec setsid --wait bash -c 'echo -19 > /proc/self/autogroup && exec nice -n -19 "$@"' bash "${bench[@]}"
else
  echo "run.sh: warning: cannot raise the priority (needs root or CAP_SYS_NICE); running at normal priority" >&2
  exec "${bench[@]}"
fi
