#!/usr/bin/env bash
# Create .venv with CPython 3.12 when it is missing, and (re)install the pinned requirements
# and this package only when requirements.txt, setup.py or package.xml changed.
# Called by every `make` target; prints nothing when the environment is up to date.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=.venv
STAMP=$VENV/.robolab_installed

find_python312() {
  local cand
  for cand in python3.12 python3; do
    if command -v "$cand" >/dev/null 2>&1 &&
       "$cand" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))' >/dev/null 2>&1; then
      command -v "$cand"; return 0
    fi
  done
  local root
  root=$(pyenv root 2>/dev/null || echo "${PYENV_ROOT:-$HOME/.pyenv}")
  for cand in "$root"/versions/3.12*/bin/python3.12 /usr/local/bin/python3.12 /usr/bin/python3.12; do
    if [ -x "$cand" ] && "$cand" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))' \
        >/dev/null 2>&1; then
      echo "$cand"; return 0
    fi
  done
  return 1
}

if [ ! -x "$VENV/bin/python" ] ||
   ! "$VENV/bin/python" -c 'import sys; sys.exit(sys.version_info[:2] != (3, 12))' 2>/dev/null; then
  if ! PY=$(find_python312); then
    echo "robolab_ros needs CPython 3.12 (the ROS 2 Jazzy rclpy wheels exist for 3.12 only):" \
         "install it, e.g. 'pyenv install 3.12' or 'apt-get install python3.12 python3.12-venv'," \
         "then run this command again." >&2
    exit 1
  fi
  echo "creating $VENV with $PY"
  rm -rf "$VENV"
  "$PY" -m venv "$VENV"
  rm -f "$STAMP"
fi

# pip install, without the warnings this machine's extra (absent) local indexes cause
pip_quiet() {
  "$VENV/bin/python" -m pip install --quiet "$@" 2>&1 | { grep -v "' is ignored: it is neither" || true; }
}

want=$(cat requirements.txt setup.py package.xml | sha256sum | cut -d' ' -f1)
if [ "$(cat "$STAMP" 2>/dev/null)" != "$want" ]; then
  echo "installing the pinned requirements into $VENV (pybullet builds from source once, ~4 min)"
  pip_quiet --upgrade pip
  pip_quiet -r requirements.txt
  pip_quiet --no-deps -e .
  echo "$want" > "$STAMP"
fi
# numba compiles the endpoint controller's kernels into robolab_ros/control/__pycache__
# (about 10 s after a change of endpoint_kernels.py, else 0.5 s to load them), so the first
# controller process of a run loads them instead of compiling
"$VENV/bin/python" -c 'import robolab_ros.control.endpoint_kernels'
