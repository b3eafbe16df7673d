#!/usr/bin/env bash
# Installs every system dependency of the toolkit on Debian 12 (bookworm).
# Idempotent: packages already present are skipped, so a second run takes a second or two.
set -euo pipefail

PKGS=(
  build-essential cmake ninja-build pkg-config
  libopenvdb-dev libopenvdb-tools libboost-iostreams-dev python3-imath
  libembree-dev
  libopenimageio-dev openimageio-tools
  libopenexr-dev
  libopencv-dev
  libcgal-dev
  libceres-dev
  libeigen3-dev
  libglpk-dev glpk-utils
  libtbb-dev
  libgtest-dev libbenchmark-dev
  nlohmann-json3-dev libcli11-dev
  slurm-wlm munge          # knitfarm's Slurm backend and its single-node test cluster
  fonts-dejavu-core        # labels of knitfarm's contact sheets
  python3-onnx             # the test suite's ONNX decoders (tests/latent/make_decoders.py)
  python3-torch python3-torchvision python3-pil libopenblas0-pthread   # training/yarn (CPU; /usr/bin/python3 only)
  unzip                    # scripts/install-onnxruntime.sh
  clang-14 libclang-rt-14-dev llvm-14   # scripts/fuzz.sh: libFuzzer, the sanitizers' runtimes, llvm-symbolizer
)

missing=()
for p in "${PKGS[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
HERE="$(cd "$(dirname "$0")" && pwd)"

if [ ${#missing[@]} -eq 0 ]; then
  echo "setup: all ${#PKGS[@]} packages present"
  $SUDO "$HERE/install-onnxruntime.sh"
  exit 0
fi

echo "setup: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
$SUDO "$HERE/install-onnxruntime.sh"
echo "setup: done"
