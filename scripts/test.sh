#!/usr/bin/env bash
# The README's test command: set up .venv, then run the whole suite. pytest's exit code 5 ("no tests
# collected") is a failure here: a suite that collects nothing is broken, not green.
#   scripts/test.sh              every tier, in two pytest processes side by side: the graph tier (mostly waiting on
#                                other processes' messages) beside the rest (mostly computing); each on its own domains
#   scripts/test.sh ARGS...      one pytest process with ARGS (e.g. `-m fast`, a test file)
set -uo pipefail
cd "$(dirname "$0")/.."
./scripts/bootstrap.sh baselines || exit 1   # the comparison tests need morl-baselines, the rclpy ones ROS 2

status() {   # pytest's exit code as this script reports it
  if [ "$1" -eq 5 ]; then echo "pytest collected no tests: treating as failure" >&2; return 1; fi
  return "$1"
}

if [ "$#" -gt 0 ]; then
  .venv/bin/python -m pytest -q "$@"
  status $?
  exit $?
fi

logs=$(mktemp -d)
.venv/bin/python -m pytest -q -p no:cacheprovider -m graph > "$logs/graph.log" 2>&1 &
graph=$!
.venv/bin/python -m pytest -q -p no:cacheprovider -m "not graph" > "$logs/rest.log" 2>&1 &
rest=$!
wait "$graph"; graph_rc=$?
wait "$rest"; rest_rc=$?
echo "=== the graph tier (pytest -m graph)"; cat "$logs/graph.log"
echo "=== every other tier (pytest -m 'not graph')"; cat "$logs/rest.log"
rm -rf "$logs"
status "$graph_rc"; graph_rc=$?
status "$rest_rc"; rest_rc=$?
[ "$graph_rc" -eq 0 ] && [ "$rest_rc" -eq 0 ]
