#!/usr/bin/env bash
# Installs the Debian packages ginnet.cpp needs (idempotent), then configures and builds into build/.
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake pkg-config
  libeigen3-dev libopencv-dev libsuitesparse-dev libyaml-cpp-dev nlohmann-json3-dev
  libcli11-dev libspdlog-dev libfmt-dev libgtest-dev libgmock-dev libbenchmark-dev
  liborocos-kdl-dev libonnx-dev libprotobuf-dev python3-onnx python3-opencv
  libopenmpi-dev openmpi-bin parallel
  pybind11-dev python3-dev python3-numpy python3-pytest  # the Python module ginnet (optional at build time) and its tests
  libdnnl-dev ocl-icd-opencl-dev  # bench/onednn_ginnet only (the oneDNN anchor); the product does not link it
  libcpp-httplib-dev  # `grasp label`'s HTTP server (optional at build time: without it the command says so)
  chromium chromium-driver python3-selenium  # the labelling page's browser test (LabelPage.*; skipped without them, failed in CI)
  # ROS 1 for `grasp ros-node` (optional at build time; CMake skips the node without them): roscpp, the
  # messages it speaks (headers and .msg definitions: the build regenerates the headers for C++20),
  # gencpp for them and for baxter_core_msgs/JointCommand, and rosmaster for the tests.
  libroscpp-dev libsensor-msgs-dev libgeometry-msgs-dev libstd-msgs-dev libstd-srvs-dev
  ros-sensor-msgs ros-geometry-msgs ros-std-msgs ros-std-srvs python3-gencpp python3-genmsg python3-rosmaster
  # the ROS conventions of the node (docs/ros.md): tf2, message_filters, image_transport (and its raw plugin),
  # image_geometry, cv_bridge, nodelet (its library, pluginlib and the `nodelet` tool), roslaunch for the
  # launch file, the diagnostics / marker / tf message definitions gencpp regenerates, rosbag
  libtf2-ros-dev libmessage-filters-dev libimage-geometry-dev libimage-transport-dev libcv-bridge-dev
  libnodelet-dev libnodeletlib-dev libnodeletlib-tools pluginlib-dev python3-roslaunch
  libdiagnostic-msgs-dev libvisualization-msgs-dev librosbag-dev
  ros-diagnostic-msgs ros-visualization-msgs ros-tf2-msgs
)
# Node.js for the ONNX Runtime parity test and `grasp bench --onnx` (a machine may have its own).
command -v npm > /dev/null || PACKAGES+=(nodejs npm)
# Extra packages a caller needs on top (scripts/fuzz.sh: clang and its libFuzzer runtime).
read -r -a extra <<< "${GRASP_EXTRA_PACKAGES:-}"
PACKAGES+=("${extra[@]}")

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  echo "setup: installing ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "setup: all ${#PACKAGES[@]} Debian packages already installed"
fi

# ONNX Runtime, a test-side runtime only: npm's onnxruntime-node bundles the Linux x64 CPU library
# (--ignore-scripts: its install script would fetch GPU libraries, not needed here).
ORT_VERSION=1.31.1
if [[ ! -f build/npm/node_modules/onnxruntime-node/package.json ]]; then
  mkdir -p build/npm
  npm install --prefix build/npm --ignore-scripts --no-audit --no-fund --loglevel=error "onnxruntime-node@$ORT_VERSION" ||
    echo "setup: npm could not install onnxruntime-node; its tests will fail" >&2
fi

[[ ${GRASP_SKIP_BUILD:-0} == 1 ]] && exit 0  # scripts/test.sh --sanitize builds its own folder
BUILD_TYPE="${GRASP_BUILD_TYPE:-Release}"
JOBS="${GRASP_JOBS:-$(nproc)}"
cmake -S . -B build -DCMAKE_BUILD_TYPE="$BUILD_TYPE" ${GRASP_CMAKE_ARGS:-}
cmake --build build -j "$JOBS"
echo "setup: built into build/ ($BUILD_TYPE)"
