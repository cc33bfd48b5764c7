#!/usr/bin/env bash
# Install volvis and everything it needs on a fresh Debian machine (run as root, or with sudo).
#   tools/install.sh          the application (CLI + GUI)
#   tools/install.sh --test   also the test tools (and Chromium, for the notebook's browser test)
set -euo pipefail
cd "$(dirname "$0")/.."

# Shared libraries Qt's xcb/offscreen platforms load; installed only when one is missing.
system_packages=(libegl1 libgl1 libxkbcommon0 libxkbcommon-x11-0 libfontconfig1 libdbus-1-3
  libxcb-cursor0 libxcb-icccm4 libxcb-keysyms1 libxcb-image0 libxcb-render-util0 libxcb-shape0)
# The notebook's browser test drives Debian's Chromium (never a browser downloaded at run time).
[ "${1:-}" = "--test" ] && system_packages+=(chromium)
missing=()
for p in "${system_packages[@]}"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
if [ ${#missing[@]} -gt 0 ] && command -v apt-get >/dev/null 2>&1; then
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq "${missing[@]}"
fi

extras="gui"
[ "${1:-}" = "--test" ] && extras="gui,test"
# For the app, pip skips byte-compiling (a third of its time): the first launch compiles what it
# imports, and the rest is compiled in the background below. The tests start many processes and
# get it all compiled now.
no_compile="--no-compile"
[ "${1:-}" = "--test" ] && no_compile=""
python3 -m pip install --quiet --disable-pip-version-check $no_compile -e ".[${extras}]"
# Compile the render kernels once (cached on disk) so frames do not wait for them. The tests use
# every kernel: compile them all now. For the app, compile in the background (the app's first
# technique first, about half a minute): the app opens at once, shows a preview of the volume
# and its first real frame as soon as that kernel is cached.
if [ "${1:-}" = "--test" ]; then
  volvis warmup
else
  log="${XDG_CACHE_HOME:-$HOME/.cache}/volvis/warmup.log"
  mkdir -p "$(dirname "$log")"
  site=$(python3 -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')
  # The kernels first (the app's first real frame waits for them), then the byte-compiling.
  nohup nice sh -c 'volvis warmup; python3 -m compileall -q -j 0 "$1" >/dev/null' sh "$site" \
    >"$log" 2>&1 &
  echo "volvis: the render kernels compile in the background for about a minute (log: $log)"
fi
