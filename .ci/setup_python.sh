#!/usr/bin/env bash
# Creates .venv (in the current directory) with h5py and numpy, for tests/check_h5.py.
# Idempotent: an existing venv that already imports both is left as it is.
set -euo pipefail
VENV="${VENV:-.venv}"
PY="${PYTHON:-python3}"
if [ -x "$VENV/bin/python" ] && "$VENV/bin/python" -c "import h5py, numpy" 2>/dev/null; then
    echo "setup_python: $VENV already has h5py and numpy"
    exit 0
fi
if [ ! -x "$VENV/bin/python" ]; then
    "$PY" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --upgrade pip
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check h5py numpy
"$VENV/bin/python" -c "import h5py, numpy; print('setup_python: h5py', h5py.__version__, 'numpy', numpy.__version__)"
