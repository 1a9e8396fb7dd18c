#!/usr/bin/env bash
# One entry point for a fresh machine:  ./dev.sh demo [study args] | ./dev.sh test [pytest args]
# Creates .venv/ (Python >= 3.12, found under pyenv when `python3` is older) on first use.
set -euo pipefail
cd "$(dirname "$0")"

find_python() {
  for cand in "${PYTHON:-}" python3.12 python3; do
    [ -n "$cand" ] || continue
    if command -v "$cand" >/dev/null 2>&1 && "$cand" -c 'import sys; sys.exit(sys.version_info < (3, 12))' 2>/dev/null; then
      command -v "$cand"; return
    fi
  done
  local root; root=$(pyenv root 2>/dev/null || echo "$HOME/.pyenv")
  for cand in "$root"/versions/3.1[2-9]*/bin/python3.1[2-9]; do
    [ -x "$cand" ] && { echo "$cand"; return; }
  done
  echo "dev.sh: no Python >= 3.12 found (set PYTHON=/path/to/python3.12)" >&2; exit 1
}

apt_install() {
  # $1: what it is for; the rest: Debian packages. Root + apt-get, else one line saying what to install.
  local why=$1; shift
  if command -v apt-get >/dev/null 2>&1 && [ "$(id -u)" = 0 ]; then
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq "$@" >/dev/null) \
      || echo "dev.sh: could not install $* ($why)" >&2
  else
    echo "dev.sh: for $why run: sudo apt-get install $*" >&2
  fi
}

system_packages() {
  # Headless MuJoCo rendering on CPU uses OSMesa (MUJOCO_GL=osmesa; on a GPU host use egl).
  ldconfig -p 2>/dev/null | grep -q 'libOSMesa' || apt_install "headless MuJoCo rendering" libosmesa6 libegl1 libgl1
  # torchcodec (LeRobot's default video decoder, ~2x faster than pyav here) loads FFmpeg's shared libraries.
  ldconfig -p 2>/dev/null | grep -q 'libavcodec.so.59' \
    || apt_install "torchcodec video decoding" libavcodec59 libavformat59 libavutil57 libswscale6 libswresample4 \
      libavdevice59 libavfilter8
}

setup() {
  system_packages  # cheap when present (an ldconfig lookup each)
  if [ ! -x .venv/bin/python ]; then
    "$(find_python)" -m venv .venv
  fi
  if [ ! -f .venv/.installed ] || [ pyproject.toml -nt .venv/.installed ]; then
    .venv/bin/python -m pip install -q --upgrade pip
    .venv/bin/python -m pip install -q -e ".[test,aria]"
    touch .venv/.installed
  fi
}

export MUJOCO_GL=${MUJOCO_GL:-osmesa}
cmd=${1:-help}; shift || true
case "$cmd" in
  demo) setup; exec .venv/bin/python examples/pusht_sim/run_study.py --scale smoke "$@" ;;
  test) setup; exec .venv/bin/python -m pytest -q -ra --durations=15 "$@" ;;
  setup) setup ;;
  *) echo "usage: ./dev.sh demo | test [pytest args] | setup" >&2; exit 2 ;;
esac
