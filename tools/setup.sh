#!/usr/bin/env bash
# Idempotent set-up: Debian packages (as root, or with sudo) and the PyPI venv.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
venv=$root/.venv
stamp=$venv/.tams_pour-setup
packages=$(grep -vE '^\s*(#|$)' "$root/tools/apt-packages.txt")
web_lock=$root/web/package-lock.json
want=$(cat "$root/tools/apt-packages.txt" "$root/tools/requirements.txt" "$root/tools/constraints.txt" \
       $( [ -f "$web_lock" ] && echo "$web_lock" ) | sha256sum | cut -d' ' -f1)

missing=()
for p in $packages; do
  dpkg-query -W -f='${db:Status-Status}\n' "$p" 2>/dev/null | grep -qx installed || missing+=("$p")
done

if [ ${#missing[@]} -eq 0 ] && [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
  echo "setup: up to date (Debian packages present, venv $venv current)"
  exit 0
fi

npm_pid=
if [ -f "$root/web/package.json" ]; then     # node and npm come with the machine: beside apt
  echo "setup: installing the web page's npm packages (web/package-lock.json)"
  (cd "$root/web" && npm ci --no-audit --no-fund --silent) &
  npm_pid=$!
fi

if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${#missing[@]} Debian packages: ${missing[*]}"
  sudo=""
  [ "$(id -u)" -eq 0 ] || sudo=sudo
  export DEBIAN_FRONTEND=noninteractive
  $sudo apt-get update -qq
  # unsafe-io: dpkg skips its fsync after each file (a crash meanwhile: set up again)
  $sudo apt-get install -y -qq --no-install-recommends -o Dpkg::Options::=--force-unsafe-io \
    "${missing[@]}" >/dev/null
fi

if [ ! -x "$venv/bin/python3" ]; then
  echo "setup: creating venv $venv (Debian python, system site packages visible)"
  /usr/bin/python3 -m venv --system-site-packages "$venv"
fi
echo "setup: installing pinned PyPI packages into the venv"
PIP_DISABLE_PIP_VERSION_CHECK=1 "$venv/bin/pip" install -q \
  -c "$root/tools/constraints.txt" -r "$root/tools/requirements.txt" 2>&1 \
  | { grep -v "^WARNING: Location 'file:" || true; }
"$venv/bin/python3" - <<'PY'
import numpy, sys
if not numpy.__file__.startswith('/usr/lib/python3/dist-packages'):
    sys.exit(f'setup: numpy comes from {numpy.__file__}, not from Debian')
PY
if [ -n "$npm_pid" ]; then
  wait "$npm_pid" || { echo "setup: npm ci failed (web/package-lock.json)"; exit 1; }
fi
echo "$want" > "$stamp"
echo "setup: done"
