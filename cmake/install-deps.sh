#!/usr/bin/env bash
# Installs the Debian 12 packages backhoe-bench needs, only those missing. Idempotent: a second
# run installs nothing and makes no network access. Runs as root (or through sudo if present).
set -euo pipefail

# Build tools, then one line per dependency of ARCHITECTURE.md that the code uses so far.
PACKAGES=(
  cmake ninja-build g++ pkg-config clang-format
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
  chromium                         # tests: the report's 3D viewer in headless Chromium
  clang libclang-rt-14-dev         # libFuzzer harnesses (tests/fuzz) and the sanitizer build
  nlohmann-json3-dev libcli11-dev libspdlog-dev  # JSON, command line, logging
  libgtest-dev libgmock-dev libbenchmark-dev     # tests and micro benchmarks
)

missing=()
for pkg in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$pkg")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#PACKAGES[@]} packages present"
  exit 0
fi

SUDO=""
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
