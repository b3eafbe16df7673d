#!/usr/bin/env bash
# Installs the ONNX Runtime C API into /opt/onnxruntime (ORT_PREFIX overrides); idempotent.
# Debian 12 does not package it, so its two halves come from registries this machine reaches:
#   - the library: libonnxruntime.so from the PyPI wheel "onnxruntime" (manylinux_2_28: glibc
#     2.28 or newer, bookworm has 2.36; it needs nothing but libc, libstdc++ and libgcc);
#   - the headers: onnxruntime_c_api.h from Debian trixie's libonnxruntime-dev, downloaded with
#     apt through a private state directory and unpacked, not installed (the system's apt
#     sources and dpkg database stay as they are).
# The C API is versioned: a program built against the 1.21 header asks the 1.32 library for
# API 21 (OrtGetApiBase()->GetApi(ORT_API_VERSION)), which the library still serves.
set -euo pipefail
PREFIX=${ORT_PREFIX:-/opt/onnxruntime}
VERSION=${ORT_VERSION:-1.32.0}
if [[ -f $PREFIX/include/onnxruntime_c_api.h && -f $PREFIX/lib/libonnxruntime.so.$VERSION ]]; then
  echo "install-onnxruntime: $VERSION present in $PREFIX"
  exit 0
fi
WORK=$(mktemp -d)
trap 'rm -rf "$WORK"' EXIT
echo "install-onnxruntime: fetching ONNX Runtime $VERSION into $PREFIX"

# 1. The library from the wheel (a zip): only its shared objects.
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.11 \
  --platform manylinux_2_28_x86_64 -d "$WORK" "onnxruntime==$VERSION"
unzip -q -j -o "$WORK"/onnxruntime-*.whl 'onnxruntime/capi/libonnxruntime.so*' \
  'onnxruntime/capi/libonnxruntime_providers_shared.so' -d "$WORK/lib"
mkdir -p "$PREFIX/lib"
install -m 0755 "$WORK"/lib/libonnxruntime* "$PREFIX/lib/"
ln -sf "libonnxruntime.so.$VERSION" "$PREFIX/lib/libonnxruntime.so.1"  # its SONAME
ln -sf libonnxruntime.so.1 "$PREFIX/lib/libonnxruntime.so"

# 2. The headers from trixie's -dev package, with apt pointed at a temporary source list.
A=$WORK/apt
mkdir -p "$A/lists/partial" "$A/cache/archives/partial" "$A/sources.list.d"
if [[ -f /etc/apt/sources.list.d/debian.sources ]]; then
  awk 'BEGIN { RS = ""; ORS = "\n\n" } /Suites:.*bookworm/ && !/security/' /etc/apt/sources.list.d/debian.sources |
    sed 's/^Suites:.*/Suites: trixie/' >"$A/sources.list.d/trixie.sources"
else
  echo "deb http://deb.debian.org/debian trixie main" >"$A/sources.list.d/trixie.list"
fi
APT=(-o APT::Sandbox::User=root -o Dir::Etc::SourceList=/dev/null -o "Dir::Etc::SourceParts=$A/sources.list.d"
     -o "Dir::State::Lists=$A/lists" -o "Dir::Cache=$A/cache" -o Dir::State::status=/dev/null)
apt-get "${APT[@]}" update -qq
(cd "$WORK" && apt-get "${APT[@]}" download -qq libonnxruntime-dev)
dpkg-deb -x "$WORK"/libonnxruntime-dev_*.deb "$WORK/dev"
mkdir -p "$PREFIX/include"
cp -r "$WORK/dev/usr/include/onnxruntime/." "$PREFIX/include/"
echo "install-onnxruntime: $(grep -m1 'define ORT_API_VERSION' "$PREFIX/include/onnxruntime_c_api.h") with library $VERSION"
