#!/usr/bin/env bash
# Every test: the lint and type gate (ruff, mypy, ESLint and node --test for the page), the
# pytest suites without a master (every folder of test/ but rostest/: they mirror src/), and
# each rostest suite (test/*.test) with its own master. Prints each runner's summary; non-zero
# on failure.
#
# `all` runs the gate and the pytest suites beside the rostests, in the idle scheduling class
# (SCHED_IDLE, idle I/O): the rostests run the cell in real time and leave about half of the
# two cores unused, which the idle class takes without delaying them (a task of it runs only
# when no other wants the core). In sequence `make test` took 22 min here.
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
what=${1:-all}                     # all | lint | core | fast | ros
results=$root/.ws/test_results
rm -rf "$results"; mkdir -p "$results"
export ROS_HOME=$root/.ws/ros_home
export TAMS_POUR_LAB_CACHE=$results/labs   # suites asking for one simulated lab share it
failed=()
failures=$results/failed.list       # a background part's failures, one name a line
record() { echo "$1" >> "$failures"; }

run_gate() {
  echo "== lint: ruff check src bench test tools, mypy (configuration in pyproject.toml)"
  ./env.sh ruff check src bench test tools --output-format concise || record ruff
  ./env.sh mypy --no-error-summary || record mypy
  echo "== lint: the page's modules (ESLint) and their tests (node --test web/test)"
  (cd web && npm run --silent lint) || record eslint
  (cd web && node --test test/ >"$results/node-test.tap" 2>&1) \
    || { record "node --test"; tail -40 "$results/node-test.tap"; }
}

run_pytest() {
  marker=()
  [ "$what" = fast ] && marker=(-m "not slow")     # the edit-run loop: no test over ~5 s
  suites=$(for d in test/*/; do [ "$d" = test/rostest/ ] || printf '%s ' "${d%/}"; done)
  echo "== pytest: $suites(no master; one worker per core, pytest-xdist)"
  # shellcheck disable=SC2086
  ./env.sh python3 -m pytest $suites "${marker[@]}" -q -p no:cacheprovider -n "$(nproc)" \
      --junitxml="$results/pytest.xml" 2>&1 | tee "$results/pytest.log" || record pytest
}

background=
case $what in
  lint) run_gate ;;
  core|fast) run_pytest ;;
  all)
    echo "== lint and pytest: in the idle class beside the rostests that do not pour (output later)"
    ( exec >"$results/background.log" 2>&1
      chrt --idle -p 0 $BASHPID && ionice -c 3 -p $BASHPID \
        || echo "run_tests: the idle class was refused; running at the normal priority"
      run_gate; run_pytest ) &
    background=$! ;;
esac

# the suites that pour run last, alone: with `all` they wait for the gate and pytest first (a
# fresh clone's pytest in the idle class once ran on into pour_amount.test, whose server then
# planned in 6.4 s and cut late)
pouring=" fail_safe.test pour.test pour_amount.test serve.test web_page.test "
run_suite() {
    local suite=$1 name
    name=$(basename "$suite")
    echo "== rostest: $name"
    out=$results/rostest-${name%.test}.log
    start=$SECONDS
    ./env.sh rostest tams_pour "$name" >"$out" 2>&1
    rc=$?
    echo "-- $name: $((SECONDS - start)) s"
    sed -n '/^\[ROSTEST\]/,$p' "$out" | grep -E 'SUMMARY|RESULT|TESTS|ERRORS|FAILURES|passed|failed' | tail -8
    if [ $rc -ne 0 ] || ! grep -q 'RESULT: SUCCESS' "$out"; then
      failed+=("rostest $name")
      echo "-- $name failed; its output (also in $out):"
      tail -60 "$out"
    fi
}
join_background() {
  [ -n "$background" ] || return 0
  wait "$background" || true
  background=
  echo "== lint and pytest (run beside the rostests that do not pour)"
  cat "$results/background.log"
}

if [ "$what" = all ] || [ "$what" = ros ]; then
  for suite in test/*.test; do
    [ -e "$suite" ] && [[ $pouring != *" $(basename "$suite") "* ]] && run_suite "$suite"
  done
  join_background
  for suite in test/*.test; do
    [ -e "$suite" ] && [[ $pouring == *" $(basename "$suite") "* ]] && run_suite "$suite"
  done
fi
join_background
[ -s "$failures" ] && mapfile -t -O "${#failed[@]}" failed < "$failures"

if [ ${#failed[@]} -gt 0 ]; then
  # pytest's one-line summaries of what failed, last: a log's tail is often all one sees
  for log in "$results"/pytest.log "$results"/rostest-*.log; do
    [ -e "$log" ] || continue
    grep -E '^(FAILED|ERROR) |\]\[(FAILURE|ERROR)\]|^E  +[A-Za-z]*Error|TimeoutException|timed out|did not generate' "$log" | head -20 | cut -c1-400 | sed "s|^|$(basename "$log" .log): |"
  done
  echo "== FAILED: ${failed[*]}"
  exit 1
fi
echo "== all tests passed"
