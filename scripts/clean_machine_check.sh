#!/usr/bin/env bash
# The newcomer's path, checked: clone main into a temporary folder, run the README's two commands there from
# nothing (no .venv, no caches), and check what they print and write. Usage: scripts/clean_machine_check.sh [REPO]
set -uo pipefail
SOURCE=${1:-$(cd "$(dirname "$0")/.." && pwd)}
WORK=$(mktemp -d /tmp/uav_morl-clean.XXXXXX)
export UAV_MORL_CACHE="$WORK/cache"                       # no LoS table from an earlier run
status=0
check() { if eval "$2"; then echo "  ok: $1"; else echo "  FAILED: $1"; status=1; fi; }
echo "clean clone of $SOURCE (branch main) into $WORK/uav_morl"
git clone --quiet --branch main "$SOURCE" "$WORK/uav_morl" || exit 1
cd "$WORK/uav_morl"
first=$(sed -n '/^```bash$/{n;p;q}' README.md | sed 's/ *#.*$//')
second=$(sed -n '/^```bash$/{n;n;p;q}' README.md | sed 's/ *#.*$//')
echo "README command 1: $first"
start=$(date +%s)
bash -c "$first" > "$WORK/demo.log" 2>&1
rc=$?
echo "  exit $rc after $(( $(date +%s) - start )) s (setup included)"
check "demo exit status 0" '[ $rc -eq 0 ]'
check "summary table printed" 'grep -q "switched mid-flight" "$WORK/demo.log" && grep -q "data first" "$WORK/demo.log"'
check "four mission bags" '[ $(ls runs/demo/bags/mission*.mcap 2>/dev/null | wc -l) -eq 4 ]'
check "Rerun recording" '[ -s runs/demo/demo.rrd ]'
check "trajectory and front PNGs" '[ -s runs/demo/trajectories.png ] && [ -s runs/demo/front.png ]'
check "the generalist's K = 10 mission" '[ -s runs/demo/trajectory_k10.png ] && [ -s runs/demo/bags/k10.mcap ] && grep -q "K = 10" "$WORK/demo.log"'
check "commands to open the results" 'grep -q "open the results" "$WORK/demo.log"'
echo "README command 2: $second"
start=$(date +%s)
bash -c "$second" > "$WORK/test.log" 2>&1
rc=$?
echo "  exit $rc after $(( $(date +%s) - start )) s"
check "tests exit status 0" '[ $rc -eq 0 ]'
check "tests ran and passed" 'tail -3 "$WORK/test.log" | grep -Eq "[0-9]+ passed"'
tail -1 "$WORK/test.log" | sed 's/^/  pytest: /'
echo "logs: $WORK/demo.log, $WORK/test.log"
[ $status -eq 0 ] && echo "clean-machine check: PASSED" || echo "clean-machine check: FAILED"
exit $status
