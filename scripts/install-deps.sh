#!/usr/bin/env bash
# Installs the Debian packages dslam needs to build and test. Idempotent: packages already
# present are skipped, so a second run only checks.
set -euo pipefail

packages=(
  build-essential cmake pkg-config git
  libeigen3-dev libopencv-dev libceres-dev libgoogle-glog-dev libgflags-dev
  libflann-dev liblz4-dev libboost-dev libboost-system-dev
  libprotobuf-dev protobuf-compiler libv4l-dev libssl-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libopencv-viz-dev libx11-dev libxtst-dev xvfb xauth
  chromium tmux  # the mnode web view's screenshot and browser test; the terminal-status test
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

echo "install-deps: installing ${missing[*]}"
sudo_cmd=()
[ "$(id -u)" -eq 0 ] || sudo_cmd=(sudo)
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get update -qq
"${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
