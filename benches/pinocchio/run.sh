#!/usr/bin/env bash
# Pinocchio's timings of the algorithms of rmc's dynamics benchmarks, on the same arms, on this
# machine: RNEA, CRBA, the Coriolis matrix, gravity and ABA (ns per call, median).
#
#   benches/pinocchio/run.sh [OUT_DIR]          # default out/pinocchio; writes pinocchio.json
#
# Installs Pinocchio (PyPI `pin`, with its headers) and Eigen's headers (`cmeel-eigen`) in a
# virtual environment if they are missing ($RMC_PIN_VENV, default /tmp/rmc-pinocchio-venv),
# exports rmc's models and benchmark state (cargo example `bench_models`), builds Pinocchio's
# models of the same arms and checks them against rmc's (models.py), then compiles bench.cpp
# header-only with g++ -O3 -march=native and runs it. $RMC_PIN_SECONDS: seconds of measurement
# per algorithm (default 2, criterion's). RMC_PIN_BUILD_ONLY=1: install and compile, no run.
# Idempotent: the venv and the binary are reused while bench.cpp, the flags and g++ are the
# same. The first install (~500 MB, pin 4.1.0 and its cmeel deps) took 20 s here; the compile
# takes ~2.5 min of CPU (4 to 14 min on the loaded 2-vCPU guest). Not part of CI: a benchmark, not a test.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
repo="$(cd "$here/../.." && pwd)"
out="${1:-$repo/out/pinocchio}"
venv="${RMC_PIN_VENV:-/tmp/rmc-pinocchio-venv}"
seconds="${RMC_PIN_SECONDS:-2}"
mkdir -p "$out"

if ! "$venv/bin/python" -c "import pinocchio" 2>/dev/null; then
    echo "run.sh: installing Pinocchio (pip install pin==4.1.0 cmeel-eigen) into $venv ..." >&2
    python3 -m venv "$venv"
    "$venv/bin/pip" install --quiet "pin==4.1.0" cmeel-eigen
fi
prefix="$("$venv/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/cmeel.prefix"
if [ ! -d "$prefix/include/eigen3" ]; then
    "$venv/bin/pip" install --quiet cmeel-eigen
fi
for d in "$prefix/include/pinocchio" "$prefix/include/eigen3" "$prefix/include/boost"; do
    [ -d "$d" ] || { echo "run.sh: $d missing: the pin / cmeel-eigen wheels did not install their headers" >&2; exit 2; }
done

# Header-only: the algorithms are compiled here, for this CPU, with these flags (the strictest
# Pinocchio: faster than the wheel's libpinocchio_default.so, which is built for any x86-64).
flags="-std=c++17 -O3 -march=native -DNDEBUG"
defs="-DBOOST_MPL_LIMIT_LIST_SIZE=30 -DBOOST_MPL_LIMIT_VECTOR_SIZE=30 -DBOOST_MPL_CFG_NO_PREPROCESSED_HEADERS -DBOOST_FUSION_INVOKE_MAX_ARITY=12"
bin="$out/bench"
stamp="$(g++ --version | head -1) $flags $defs $prefix $(sha256sum "$here/bench.cpp" | cut -c1-16)"
if [ ! -x "$bin" ] || [ "$(cat "$bin.stamp" 2>/dev/null)" != "$stamp" ]; then
    echo "run.sh: compiling bench.cpp against Pinocchio's headers (g++ $flags; ~2.5 min of CPU, warnings in $out/bench-build.log) ..." >&2
    rm -f "$bin" "$bin.stamp"
    # shellcheck disable=SC2086
    if ! g++ $flags $defs -DRMC_PIN_FLAGS="\"$flags\"" -I"$prefix/include" -I"$prefix/include/eigen3" \
        "$here/bench.cpp" -o "$bin" > "$out/bench-build.log" 2>&1; then
        grep -m 20 "error" "$out/bench-build.log" >&2 || tail -20 "$out/bench-build.log" >&2
        exit 1
    fi
    echo "$stamp" > "$bin.stamp"
fi
[ -z "${RMC_PIN_BUILD_ONLY:-}" ] || exit 0

echo "run.sh: rmc's models and benchmark state ..." >&2
(cd "$repo" && cargo run --quiet --release -p rmc-benches --example bench_models) > "$out/rmc-models.json"
"$venv/bin/python" "$here/models.py" "$out/rmc-models.json" "$out"

"$bin" "$out" "$out/pinocchio.json" "$seconds"
echo "run.sh: wrote $out/pinocchio.json" >&2
