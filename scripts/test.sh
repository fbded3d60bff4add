#!/usr/bin/env bash
# The README's test command: set up .venv, then run the whole suite. pytest's exit code 5 ("no tests
# collected") is a failure here: a suite that collects nothing is broken, not green.
set -uo pipefail
cd "$(dirname "$0")/.."
./scripts/bootstrap.sh baselines || exit 1   # the comparison tests need morl-baselines, the rclpy ones ROS 2
.venv/bin/python -m pytest -q "$@"
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "pytest collected no tests: treating as failure" >&2
  exit 1
fi
exit "$rc"
