#!/usr/bin/env bash
# rmc's dynamics against Pinocchio in one run: criterion's dynamics benchmark, then Pinocchio's
# timings of the same algorithms on the same arms (benches/pinocchio/run.sh), back to back on
# this machine, then the README table from the two (benches/criterion_table.py).
#
#   benches/dynamics_vs_pinocchio.sh            # prints the table
#   benches/dynamics_vs_pinocchio.sh --readme   # and writes it into README.md
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
echo "[1/3] criterion: cargo bench -p rmc-benches --bench dynamics -- 'slotine|ur5/|panda/' ..." >&2
cargo bench -p rmc-benches --bench dynamics -- '^(slotine-li-2link|ur5|panda)/' >&2
echo "[2/3] Pinocchio: benches/pinocchio/run.sh ..." >&2
benches/pinocchio/run.sh out/pinocchio
echo "[3/3] the table ..." >&2
if [ "${1:-}" = "--readme" ]; then
    python3 benches/criterion_table.py slotine-li-2link ur5 panda --pinocchio out/pinocchio/pinocchio.json --readme README.md
else
    python3 benches/criterion_table.py slotine-li-2link ur5 panda --pinocchio out/pinocchio/pinocchio.json
fi
