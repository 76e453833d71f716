#!/usr/bin/env bash
# rmc's dynamics against Pinocchio in one run: criterion's dynamics benchmark, then Pinocchio's
# timings of the same algorithms on the same arms (benches/pinocchio/run.sh), back to back on
# this machine, then the README table from the two (benches/criterion_table.py).
#
#   benches/dynamics_vs_pinocchio.sh            # prints the table
#   benches/dynamics_vs_pinocchio.sh --readme   # and writes it into README.md (between the
#                                               # <!-- rmc-vs-pinocchio:start/end --> markers)
#
# Compared: RNEA, CRBA, the Coriolis matrix, gravity and ABA on the 2-link arm, the UR5 and the
# Panda (rmc's built-ins; Pinocchio's models of them are checked equal to rmc's at the benchmark
# state before anything is timed), median ns per call. The table's note records the date, the
# machine, the load, the flags of both sides and this command; the exit status is 1 when an
# algorithm misses the target (rmc ≤ 0.8 × Pinocchio), after the table is written.
#
# Idempotent: Pinocchio (PyPI `pin`) is installed into a venv once ($RMC_PIN_VENV, default
# /tmp/rmc-pinocchio-venv, ~500 MB, ~20 s) and bench.cpp compiled once (~2.5 min of CPU);
# later runs reuse both and overwrite out/pinocchio/ and the README table. The measurement
# itself takes ~2 min (criterion ~1.3, Pinocchio ~0.6). Run it on an otherwise idle machine:
# the two sides are timed one after the other, so a load that changes between them skews the
# ratio.
set -euo pipefail
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$repo"
command="benches/dynamics_vs_pinocchio.sh${1:+ $1}"
# Both builds first, so that the two measurements follow each other with nothing in between.
echo "[0/3] builds: cargo bench --no-run, Pinocchio's venv and bench.cpp ..." >&2
cargo bench -p rmc-benches --bench dynamics --no-run >&2
RMC_PIN_BUILD_ONLY=1 benches/pinocchio/run.sh out/pinocchio
(cargo build --quiet --release -p rmc-benches --example bench_models) >&2
# The run starts here: the load now, and criterion's results must be newer than this.
since="$(date +%s)"
started="$(date -u '+%Y-%m-%d %H:%M UTC')"
load_start="$(cut -d' ' -f1-3 /proc/loadavg 2>/dev/null || echo '?')"
echo "[1/3] criterion: cargo bench -p rmc-benches --bench dynamics -- '^(slotine-li-2link|ur5|panda)/' ..." >&2
cargo bench -p rmc-benches --bench dynamics -- '^(slotine-li-2link|ur5|panda)/' >&2
echo "[2/3] Pinocchio: benches/pinocchio/run.sh ..." >&2
benches/pinocchio/run.sh out/pinocchio
echo "[3/3] the table ..." >&2
args=(slotine-li-2link ur5 panda --pinocchio out/pinocchio/pinocchio.json --since "$since"
    --started "$started" --load-start "$load_start" --command "$command")
if [ "${1:-}" = "--readme" ]; then
    args+=(--readme README.md)
fi
python3 benches/criterion_table.py "${args[@]}"
