#!/usr/bin/env bash
# Install jamfam's build dependencies from Debian 12 packages (apt-get), skipping
# packages that are already present. Safe to run repeatedly.
#   --cluster: also SLURM and munge (slurm-wlm, munge), for the one-node SLURM test
#              (tests/slurm_test.sh, CTest label `cluster`) and scripts/slurm/.
set -euo pipefail
cluster=0
case "${1:-}" in
  "") ;;
  --cluster) cluster=1 ;;
  *) echo "install-deps: unknown argument '$1' (usage: install-deps.sh [--cluster])" >&2; exit 2 ;;
esac
pkgs=(
  build-essential cmake pkg-config
  libeigen3-dev          # Eigen 3.4: dense and sparse linear algebra
  libsuitesparse-dev     # UMFPACK / SPQR / CHOLMOD for the Newton solves
  coinor-libipopt-dev    # Ipopt (onset as an NLP; later issues)
  libcgal-dev            # CGAL regular triangulations (neighbour search; later issues)
  catch2                 # Catch2 2.13 unit tests
  libnauty2-dev          # nauty: canonical labelling for network keys
  libsqlite3-dev         # the catalogue (later issues)
  libcli11-dev           # command line of the jamfam executable
  nlohmann-json3-dev     # JSON Lines packing format
  libfmt-dev             # formatting
  python3-matplotlib     # figures from the CSV tables (scripts/plot_stats.py)
  sqlite3                # the sqlite3 shell, to inspect catalogues
  python3-dev            # the Python package (python/, docs/python.md): headers of /usr/bin/python3
  pybind11-dev           # its bindings (pybind11 2.10)
  python3-pybind11
  python3-numpy          # numpy in and out
  python3-pytest         # its tests (CTest test `python`)
  python3-scipy          # scipy.sparse matrices from contact_matrix / hessian; bench/compare_hits.py
)
[ "$cluster" -eq 1 ] && pkgs+=(slurm-wlm munge)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed' || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#pkgs[@]} packages present"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
