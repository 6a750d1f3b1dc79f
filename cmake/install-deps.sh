#!/usr/bin/env bash
# Installs the Debian 12 packages backhoe-bench needs, only those missing. Idempotent: a second
# run installs nothing and makes no network access. Runs as root (or through sudo if present).
set -euo pipefail

# Build tools, then one line per dependency of ARCHITECTURE.md that the code uses so far.
PACKAGES=(
  cmake ninja-build g++ pkg-config clang-format
  universal-ctags                  # tests: function_length_test measures functions with ctags
  libeigen3-dev                    # linear algebra
  liburdfdom-dev liburdfdom-tools  # URDF loading; check_urdf for the tests
  libyaml-cpp-dev                  # scene files
  libfcl-dev libccd-dev            # exact collision and distance, fcl::OcTree
  liboctomap-dev                   # the collision map (perceived octree backend)
  libpcl-dev                       # perception: VoxelGrid, RANSAC planes, clustering, PCD/PLY
  libopencv-calib3d-dev libopencv-imgproc-dev  # perception: StereoBM block matching
  libembree-dev                    # perception: ray casting the scene for simulated sensors
  libompl-dev                      # sampling-based baselines (RRT, RRTConnect, PRM, ...)
  libboost-graph-dev               # A* on the joint lattice
  libbullet-dev                    # execution harness: btMultiBody arm, particle soil
  libsqlite3-dev sqlite3           # results database in OMPL's benchmark schema
  libassimp-dev assimp-utils       # failure meshes (glTF export); tests load them in a real importer
  libpng-dev                       # tests: reading the viewer screenshot
  python3-matplotlib               # report plots, run by /usr/bin/python3
  libcmark-gfm-dev libcmark-gfm-extensions-dev  # report: Markdown (GFM tables) to HTML
  libfmt-dev                       # report: number formatting
  ompl-demos                       # tests: OMPL's ompl_benchmark_statistics log parser
  r-base-core r-cran-shiny r-cran-shinyjs r-cran-dplyr r-cran-dbplyr r-cran-rsqlite r-cran-tidyr
  r-cran-ggplot2 r-cran-hmisc r-cran-markdown  # tests: Planner Arena's R server (below)
  libkdl-parser-dev liborocos-kdl-dev  # tests: the URDFs through KDL
  libsdformat-dev ignition-tools   # tests: `ign sdf -k`, Gazebo's SDF checker
  chromium                         # tests: the report's 3D viewer in headless Chromium
  clang libclang-rt-14-dev         # libFuzzer harnesses (tests/fuzz) and the sanitizer build
  nlohmann-json3-dev libcli11-dev libspdlog-dev  # JSON, command line, logging
  libgtest-dev libgmock-dev libbenchmark-dev     # tests and micro benchmarks
)

# Planner Arena (Debian's ompl-plannerarena 1.5.2) for the tests: installed when apt can, else
# (its dependency r-cran-v8 needs Debian's nodejs, which a machine with another nodejs cannot
# take) the same Debian package unpacked under /opt/ompl-plannerarena. Debian has no
# r-cran-pool; the test stands in for its dbPool() (tests/bench/plannerarena_check.R).
install_plannerarena() {
  [ -f /usr/share/ompl/plannerarena/server.R ] && return 0
  [ -f /opt/ompl-plannerarena/usr/share/ompl/plannerarena/server.R ] && return 0
  if $SUDO apt-get install -y -q --no-install-recommends ompl-plannerarena >/dev/null 2>&1; then
    return 0
  fi
  local tmp
  tmp=$(mktemp -d)
  chmod 755 "$tmp"
  (cd "$tmp" && apt-get download ompl-plannerarena)
  $SUDO mkdir -p /opt/ompl-plannerarena
  $SUDO dpkg-deb -x "$tmp"/ompl-plannerarena_*.deb /opt/ompl-plannerarena
  rm -rf "$tmp"
}

missing=()
for pkg in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$pkg")
  fi
done

SUDO=""
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  if [ "$(id -u)" -eq 0 ] || command -v sudo >/dev/null; then
    [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    install_plannerarena
  fi
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null; then
    SUDO="sudo"
  else
    echo "install-deps: missing packages: ${missing[*]}" >&2
    echo "install-deps: not root and no sudo; install them with apt-get as root" >&2
    exit 1
  fi
fi

echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -q
$SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
install_plannerarena
