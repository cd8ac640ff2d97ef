#!/usr/bin/env bash
# Instructions per call of every kernel of the benchmark suite, under callgrind (deterministic,
# unlike wall time on a shared machine).
#
#   scripts/icount.sh                 # all kernels, f32 and f64
#   scripts/icount.sh pipeline/       # kernels whose name contains "pipeline/"
#   TYPES=f32 scripts/icount.sh mixer # f32 only
#   TYPES=f32 scripts/icount.sh hotpath   # the PX4-comparison setup: hotpath/{rust,c}/{const,kappa}/{unsat,sat}
#
# Method: `examples/icount.rs` runs one kernel on the same input tables as `benches/core.rs`, in
# the same black_box'ed cycling loop. Each kernel runs twice under callgrind, with N1 and N2 calls
# (whole passes over the 256-entry tables); (Ir(N2) - Ir(N1)) / (N2 - N1) is the cost of one call
# including the loop, and the "net" column subtracts the loop itself (the `noop` kernel).
# Setup (table generation, LQR synthesis of the pipeline) is identical in both runs and cancels.
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v valgrind >/dev/null 2>&1; then
    echo "icount.sh: valgrind not found; skipping instruction counts (apt-get install valgrind)."
    exit 0
fi

FILTER="${1:-}"
TYPES="${TYPES:-f32 f64}"
cargo build --profile bench --example icount --features ffi --quiet
BIN=target/release/examples/icount

collected() { # kernel type calls -> instructions executed by the whole program
    valgrind --tool=callgrind --callgrind-out-file=/dev/null "$BIN" "$1" "$2" "$3" 2>&1 >/dev/null \
        | sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
}

per_call() { # kernel type -> instructions per call (one decimal)
    local n1=1024 n2=5120
    case "$1" in lqr/*) n1=4 n2=36 ;; esac
    local a b
    a=$(collected "$1" "$2" "$n1")
    b=$(collected "$1" "$2" "$n2")
    awk -v a="$a" -v b="$b" -v n1="$n1" -v n2="$n2" 'BEGIN { printf "%.1f", (b - a) / (n2 - n1) }'
}

declare -A NOOP
for ty in $TYPES; do NOOP[$ty]=$(per_call noop "$ty"); done

printf '%-48s' "kernel (instructions per call)"
for ty in $TYPES; do printf '%12s %10s' "$ty gross" "$ty net"; done
printf '\n'
"$BIN" list | grep -v '^noop$' | grep -F -- "$FILTER" | while read -r kernel; do
    printf '%-48s' "$kernel"
    for ty in $TYPES; do
        # The C ABI and the PX4-comparison setup are f32 only.
        if [[ ( "$kernel" == *ffi_step* || "$kernel" == hotpath/* ) && "$ty" == f64 ]]; then printf '%12s %10s' "-" "-"; continue; fi
        gross=$(per_call "$kernel" "$ty")
        net=$(awk -v g="$gross" -v n="${NOOP[$ty]}" 'BEGIN { printf "%.0f", g - n }')
        printf '%12s %10s' "$gross" "$net"
    done
    printf '\n'
done
printf '(loop overhead subtracted as "net": f32 %s, f64 %s instructions per call)\n' "${NOOP[f32]:-n/a}" "${NOOP[f64]:-n/a}"
