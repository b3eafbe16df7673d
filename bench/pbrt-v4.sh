#!/usr/bin/env bash
# Builds pbrt-v4 (CPU only, headless) into build/pbrt-v4 for bench/peer-compare.sh; prints the
# path of its executable. The source is PBRT_SRC where given (a tree with its submodules),
# else a recursive clone of github.com/mmp/pbrt-v4 at the commit measured in
# docs/PERFORMANCE.md. Not part of the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
PBRT_COMMIT=5f7a606806a4ac7b939131ded9d7a30ebd02416e
src=${PBRT_SRC:-build/pbrt-v4-src}
if [ ! -f build/pbrt-v4/build.ninja ]; then
  if [ ! -f "$src/CMakeLists.txt" ]; then
    git clone -q --recursive https://github.com/mmp/pbrt-v4.git "$src" >&2
    git -C "$src" checkout -q "$PBRT_COMMIT" && git -C "$src" submodule update -q --init --recursive >&2
  fi
  # No window system for glfw (pbrt always builds it, for its interactive viewer), no Git check
  # of the submodules' commits (a tree without .git has none to check).
  cmake -S "$src" -B build/pbrt-v4 -G Ninja -DCMAKE_BUILD_TYPE=Release -DCMAKE_DISABLE_FIND_PACKAGE_Git=TRUE \
    -DGLFW_BUILD_WAYLAND=OFF -DGLFW_BUILD_X11=OFF -DBUILD_TESTING=OFF >&2
fi
cmake --build build/pbrt-v4 --target pbrt_exe >&2
echo "$PWD/build/pbrt-v4/pbrt"
