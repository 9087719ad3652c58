#!/usr/bin/env bash
# mpirun for this project's multi-rank tests: every rank on this machine, talking through
# shared memory, the runtime's own traffic on loopback. Arguments pass through to mpirun:
#   scripts/mpirun.sh -n 3 target/release/examples/mpi_selftest
# Each setting is an OMPI_MCA_* variable that the caller's environment overrides.
set -euo pipefail

# Open MPI refuses to start as root unless told to twice; CI and the sandboxes run as root.
if [ "$(id -u)" -eq 0 ]; then
  export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
fi
# Point-to-point through the BTLs below (ob1), not UCX or libfabric, which pick transports of
# their own (Debian's /etc/openmpi/openmpi-mca-params.conf already leaves UCX out).
export OMPI_MCA_pml="${OMPI_MCA_pml:-ob1}"
# Ranks talk only within this process (self) and through shared memory (vader): no TCP BTL
# listening on the machine's network interfaces.
export OMPI_MCA_btl="${OMPI_MCA_btl:-self,vader}"
# The runtime's wire-up (mpirun to ranks) on loopback only; by default it also takes every
# other interface's address.
export OMPI_MCA_oob_tcp_if_include="${OMPI_MCA_oob_tcp_if_include:-lo}"
# vader copies large messages in one step with process_vm_readv (CMA), which works here. A
# container that forbids it aborts with "Read -1, expected ..., errno = 1": there, set
# OMPI_MCA_btl_vader_single_copy_mechanism=none (copies through the shared segment instead).

# More ranks than cores (4 ranks on 2 cores in CI): --oversubscribe lets mpirun start them;
# Open MPI then has waiting ranks yield the core rather than spin (mpi_yield_when_idle).
exec mpirun --oversubscribe "$@"
