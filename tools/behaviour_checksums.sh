#!/usr/bin/env bash
# Checksums of what the package computes, for a change that must not change behaviour (the
# layout by concept, say): run before and after, compare the lines.
#
#   tools/behaviour_checksums.sh OUT_FOLDER
#
# The default simulated lab (seed 1) and its extraction (CSV per motion and the summary),
# plan_report of the first 30 valid motions, scan of motion 3 every 5 deg, and 12 in-process
# amount pours closed and open loop (bench/pour_amount.py). Times of computation are left out;
# everything else is hashed as written. About 6 minutes on 2 cores.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
out=${1:?usage: tools/behaviour_checksums.sh OUT_FOLDER}
mkdir -p "$out"
cd "$root"
run() { ./env.sh "$@"; }

[ -f "$out/lab/ground_truth.json" ] || run rosrun tams_pour simulate_lab --out "$out/lab" --seed 1 >"$out/simulate_lab.log"
run rosrun tams_pour extract --bag-folder "$out/lab" --out-bag "$out/trajectories.bag" \
    --csv-folder "$out/csv" --summary-json "$out/extraction.json" --overwrite >"$out/extract.log"
run rosrun tams_pour plan_report --trajectories "$out/trajectories.bag" --limit 30 \
    --json "$out/plan_report.json" >"$out/plan_report.log"
run rosrun tams_pour scan --trajectories "$out/trajectories.bag" --id 3 --step 5 \
    --out "$out/scan" >"$out/scan.log"
run python3 bench/pour_amount.py --trajectories "$out/trajectories.bag" --count 12 \
    >"$out/pour_amount.md"

/usr/bin/python3 - "$out" <<'EOF'
import hashlib, json, os, sys
out = sys.argv[1]
def digest(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]
csv = b''.join(open(os.path.join(out, 'csv', name), 'rb').read()
               for name in sorted(os.listdir(os.path.join(out, 'csv'))))
plan = json.load(open(os.path.join(out, 'plan_report.json')))
for row in plan:
    row.pop('seconds', None)                      # how long it took, not what it computed
print(f'extraction csv        {digest(csv)}  ({len(os.listdir(os.path.join(out, "csv")))} files)')
print(f'extraction summary    {digest(open(os.path.join(out, "extraction.json"), "rb").read())}')
print(f'plan_report 30        {digest(json.dumps(plan, sort_keys=True).encode())}')
print(f'scan motion 3 step 5  {digest(open(os.path.join(out, "scan", "scan_3.json"), "rb").read())}')
print(f'12 amount pours       {digest(open(os.path.join(out, "pour_amount.md"), "rb").read())}')
EOF
