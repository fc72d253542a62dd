#!/usr/bin/env bash
# Installs what is missing (Debian packages only), creates the catkin workspace .ws/ inside the
# checkout, links this package into it and builds it (Release). Safe to run again: it only
# installs what is missing and rebuilds what changed.
#
#   scripts/setup.sh            install + build
#   MSS_SKIP_INSTALL=1 ...      build only
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# A pyenv (or any other) python3 first on PATH has no ROS modules: Debian's comes first.
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"

PACKAGES=(
  build-essential cmake catkin ros-core-dev python3-catkin-pkg python3-rospkg
  libeigen3-dev libyaml-cpp-dev googletest libgtest-dev libbenchmark-dev
  libvisualization-msgs-dev libgeometry-msgs-dev libstd-msgs-dev libstd-srvs-dev
  libinteractive-markers-dev libtf2-ros-dev libtf2-geometry-msgs-dev libtf2-eigen-dev tf2-tools
  libdiagnostic-updater-dev libdiagnostic-msgs-dev
  libdynamic-reconfigure-config-init-mutex-dev python3-dynamic-reconfigure
  librosbag-dev python3-rosbag librostest-dev python3-rostest rosbash
  python3-visualization-msgs python3-geometry-msgs python3-std-srvs python3-std-msgs
  python3-diagnostic-msgs python3-numpy python3-matplotlib libbullet-dev pkg-config
  python3-tf2-msgs python3-rosgraph-msgs rviz xvfb xdotool x11-apps imagemagick catkin-lint
  clang libclang-rt-14-dev libomp-14-dev
  qemu-user python3-yaml python3-distributed
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -gt 0 ] && [ -z "${MSS_SKIP_INSTALL:-}" ]; then
  echo "[setup] installing ${#missing[@]} Debian packages: ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -q >/dev/null
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}" >/dev/null
fi

WS="${ROOT}/.ws"
# The package in the workspace: a directory of links, one to each entry of the checkout, not one
# link to the checkout itself. The checkout holds the workspace, so a link to it made a loop that
# every `find -L` through the package walked into (rosrun printed "File system loop detected"
# twice before each command). Entries added since the last run are linked, removed ones unlinked.
PKG="${WS}/src/mass_spring_sim"
mkdir -p "${WS}/src"
[ -L "${PKG}" ] && rm "${PKG}"
mkdir -p "${PKG}"
for entry in "${ROOT}"/*; do
  [ -e "${PKG}/$(basename "${entry}")" ] || ln -s "${entry}" "${PKG}/$(basename "${entry}")"
done
for link in "${PKG}"/*; do
  [ -e "${link}" ] || rm -f "${link}"
done
cd "${WS}"
echo "[setup] building in .ws/ (catkin_make, Release)"
catkin_make -DCMAKE_BUILD_TYPE=Release \
  -DPYTHON_EXECUTABLE=/usr/bin/python3 -DPython3_EXECUTABLE=/usr/bin/python3 \
  -j"$(nproc)" "$@" > "${WS}/build.log" 2>&1 || {
  tail -n 60 "${WS}/build.log"
  echo "[setup] build failed; full log in .ws/build.log" >&2
  exit 1
}
echo "[setup] built: .ws/devel"
