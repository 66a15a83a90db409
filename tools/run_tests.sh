#!/usr/bin/env bash
# Every test: the lint and type gate (ruff, mypy, ESLint and node --test for the page), the pytest suites without a master
# (every folder of test/ but rostest/: they mirror src/), then each rostest
# suite (test/*.test) with its own master. Prints each runner's summary; non-zero on failure.
set -uo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
cd "$root"
what=${1:-all}                     # all | lint | core | fast | ros
results=$root/.ws/test_results
rm -rf "$results"; mkdir -p "$results"
export ROS_HOME=$root/.ws/ros_home
failed=()

if [ "$what" = all ] || [ "$what" = lint ]; then
  echo "== lint: ruff check src bench test tools, mypy (configuration in pyproject.toml)"
  ./env.sh ruff check src bench test tools --output-format concise || failed+=("ruff")
  ./env.sh mypy --no-error-summary || failed+=("mypy")
  echo "== lint: the page's modules (ESLint) and their tests (node --test web/test)"
  (cd web && npm run --silent lint) || failed+=("eslint")
  (cd web && node --test test/ >"$results/node-test.tap" 2>&1) \
    || { failed+=("node --test"); tail -40 "$results/node-test.tap"; }
fi

if [ "$what" = all ] || [ "$what" = core ] || [ "$what" = fast ]; then
  marker=()
  [ "$what" = fast ] && marker=(-m "not slow")     # the edit-run loop: no test over ~5 s
  suites=$(for d in test/*/; do [ "$d" = test/rostest/ ] || printf '%s ' "${d%/}"; done)
  echo "== pytest: $suites(no master; one worker per core, pytest-xdist)"
  # shellcheck disable=SC2086
  ./env.sh python3 -m pytest $suites "${marker[@]}" -q -p no:cacheprovider -n "$(nproc)" \
      --junitxml="$results/pytest.xml" 2>&1 | tee "$results/pytest.log" || failed+=("pytest")
fi

if [ "$what" = all ] || [ "$what" = ros ]; then
  for suite in test/*.test; do
    [ -e "$suite" ] || continue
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
  done
fi

if [ ${#failed[@]} -gt 0 ]; then
  # pytest's one-line summaries of what failed, last: a log's tail is often all one sees
  for log in "$results"/pytest.log "$results"/rostest-*.log; do
    [ -e "$log" ] || continue
    grep -E '^(FAILED|ERROR) |FAILURE!|TimeoutException|timed out|did not generate' "$log" | head -20 | cut -c1-400 | sed "s|^|$(basename "$log" .log): |"
  done
  echo "== FAILED: ${failed[*]}"
  exit 1
fi
echo "== all tests passed"
