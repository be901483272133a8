#!/usr/bin/env bash
# Installs the Debian packages delaylab needs, and nothing when all are present.
# The one list of build and test dependencies lives here; `deps.sh --ci` adds
# what only CI's sanitizer and fuzzing stages need (.ci/run), which `make demo`
# and `make test` never install.
set -euo pipefail
packages=(
  build-essential cmake pkg-config
  ninja-build            # the presets' generator: keeps both cores busy across targets
  libeigen3-dev          # linear algebra (core, plugins)
  libboost-dev           # Boost.DLL, header-only (plugin loader)
  libtbb-dev             # oneTBB (grid runner)
  libtomlplusplus-dev    # experiment files
  libcli11-dev           # command line
  nlohmann-json3-dev     # summary.json, --json outputs
  # Off-screen plots link only OpenCV's core and imgproc modules; a test
  # compares their text with OpenCV's freetype module, which ships only in
  # libopencv-contrib-dev (it depends on every OpenCV -dev package), and
  # OpenCVConfig.cmake only in libopencv-dev (which adds nothing else).
  libopencv-dev libopencv-contrib-dev
  libfreetype-dev libharfbuzz-dev   # the plots' text: glyphs hinted, shaped and cached (reports/src/font_face.hpp)
  libpng-dev             # decoding PNGs in tests (the reports write them with zlib: reports/src/png.cpp)
  libsqlite3-dev         # result stores of grids (--resume, --shard, merge)
  libnlopt-cxx-dev       # delaylab tune: COBYLA, the constrained derivative-free search
  libjemalloc-dev        # the delaylab command's allocator (core/cli/allocator.cpp)
  openmpi-bin libopenmpi-dev   # delaylab-mpi (mpirun -n N), built when MPI is found
  fonts-dejavu-core      # plot text
  catch2                 # unit and integration tests (v2)
  libbenchmark-dev       # tests/bench
  libslicot-dev          # independent Riccati solution (SB02OD), tests only
  python3                # tests: CSV read back (csv module), tests/hostile/hostile.py
)
ci_packages=(
  clang                  # the fuzz and tsan presets (clang++ 14)
  libclang-rt-14-dev     # libFuzzer and the sanitizers' runtimes for clang
)
if [ "${1:-}" = "--ci" ]; then
  packages=("${ci_packages[@]}")
elif [ $# -gt 0 ]; then
  echo "usage: scripts/deps.sh [--ci]" >&2
  exit 2
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
if ! command -v apt-get >/dev/null 2>&1; then
  echo "deps: missing packages: ${missing[*]}" >&2
  echo "deps: this machine has no apt-get; install the equivalents of these Debian 12 packages by hand." >&2
  exit 1
fi
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then sudo="sudo"; else
    echo "deps: missing packages: ${missing[*]}; run 'make deps' as root (no sudo here)." >&2; exit 1; fi
fi
echo "deps: installing ${missing[*]}"
$sudo apt-get update -qq
DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
