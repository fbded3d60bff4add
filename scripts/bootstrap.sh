#!/usr/bin/env bash
# Create .venv and install uav_morl with its test tools. torch comes first and pinned: on this project's
# machines `pip install torch==2.13.0` takes the CPU build from disk, where a bare `torch` would pull CUDA.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
[ -x .venv/bin/python ] || "$PYTHON" -m venv .venv
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet torch==2.13.0
.venv/bin/python -m pip install --quiet -e '.[test]'
echo "bootstrap: $(.venv/bin/python -c 'import torch, numpy, uav_morl; print("uav_morl", uav_morl.__version__, "torch", torch.__version__, "numpy", numpy.__version__)')"
