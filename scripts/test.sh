#!/usr/bin/env bash
# The README's test command: set up .venv, then run the whole suite. pytest's exit code 5 ("no tests
# collected") is a failure here: a suite that collects nothing is broken, not green.
set -uo pipefail
cd "$(dirname "$0")/.."
./scripts/bootstrap.sh baselines || exit 1   # the comparison tests need morl-baselines, the rclpy ones ROS 2
# two pytest-xdist workers per core, at most 4: much of a graph test is waiting on its node processes, so two
# workers a core keep the cores busy (6.7 min on 2 cores, against 10.1 with one a core); a module's tests stay on
# one worker, so its fixtures (the shipped policy's evaluation, a Ray session) are made once
workers=$(.venv/bin/python -c "import os; print(max(1, min(4, 2 * len(os.sched_getaffinity(0)))))")
.venv/bin/python -m pytest -q -n "$workers" --dist loadscope "$@"
rc=$?
if [ "$rc" -eq 5 ]; then
  echo "pytest collected no tests: treating as failure" >&2
  exit 1
fi
exit "$rc"
