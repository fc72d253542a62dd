# shellcheck shell=bash
# What the clang builds outside catkin share (sourced by scripts/fuzz.sh, scripts/sanitize.sh
# and scripts/tsan.sh, after their own `set -uo pipefail`):
#   ROOT          the package's checkout
#   PATH          /usr/bin first (a pyenv python3 has no ROS modules; clang, cmake from Debian)
#   clang_build SOURCE BUILD TYPE LOG TARGET [CMAKE_ARGS...]
#                 configures SOURCE (fuzz/ or fuzz/tsan/) into BUILD with clang++ and
#                 CMAKE_BUILD_TYPE=TYPE (and CMAKE_ARGS), then builds TARGET ('' for all) on
#                 every core, both at low priority; the output goes to LOG (replaced). Returns
#                 non-zero when either step failed.

# shellcheck disable=SC2034  # used by the scripts that source this file
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
export PATH="/usr/bin:/bin:/usr/sbin:/sbin:${PATH}"

clang_build() {
  local source="$1" build="$2" type="$3" log="$4" target="$5"
  shift 5
  local target_args=()
  [ -n "${target}" ] && target_args=(--target "${target}")
  mkdir -p "${build}"
  nice cmake -S "${source}" -B "${build}" -DCMAKE_CXX_COMPILER=clang++ \
    -DCMAKE_BUILD_TYPE="${type}" "$@" > "${log}" 2>&1 &&
    nice cmake --build "${build}" "${target_args[@]}" -j"$(nproc)" >> "${log}" 2>&1
}
