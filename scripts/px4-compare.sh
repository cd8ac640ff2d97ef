#!/usr/bin/env bash
# rotormix's one allocation call (rotormix_allocate) against PX4's control allocator
# (ControlAllocationSequentialDesaturation, MC_AIRMODE 0/1/2), built into one harness of our own
# (benches/px4/harness.cpp) and run on the same inputs: instructions per call (callgrind) and
# nanoseconds per call (median of per-repetition medians, A/B interleaved, pinned), with the
# ratios to PX4 airmode 1.
#
#   scripts/px4-compare.sh                      # 1000 repetitions x 1000 calls per variant and set
#   REPS=200 CALLS=1000 CPU=0 scripts/px4-compare.sh
#
# PX4's allocator sources (BSD-3-Clause, unmodified, with stand-in headers) are read from
# ../shared/px4 next to the repository (or PX4_DIR) and compiled into a temporary directory; they
# are never copied into this repository. Without them the script skips with a notice (exit 0).
# Needs cargo, g++ (x86-64: the harness reads the time-stamp counter); valgrind for the
# instruction counts (skipped with a notice when missing); taskset for pinning (optional).
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
PX4="${PX4_DIR:-$ROOT/../shared/px4}"
TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
REPS="${REPS:-1000}"
CALLS="${CALLS:-1000}"
CPU="${CPU:-1}"

if [ ! -d "$PX4/src/modules/control_allocator/ControlAllocation" ]; then
    echo "px4-compare.sh: PX4's allocator sources not found at $PX4 (set PX4_DIR); skipping the comparison."
    exit 0
fi
if [ "$(uname -m)" != x86_64 ]; then
    echo "px4-compare.sh: the harness times with the x86-64 time-stamp counter; skipping on $(uname -m)."
    exit 0
fi

TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
BIN="$TMP/harness"
CA="$PX4/src/modules/control_allocator/ControlAllocation"

echo "== build: rotormix firmware archive (cargo build -p rotormix-firmware --profile firmware) and the harness (g++ -O2)"
cargo build -p rotormix-firmware --profile firmware --quiet
g++ -O2 -std=gnu++17 -I"$PX4/stubs" -I"$PX4/src/lib" -I"$PX4/src/modules/control_allocator" -I"$CA" -Iinclude \
    benches/px4/harness.cpp "$CA/ControlAllocation.cpp" "$CA/ControlAllocationPseudoInverse.cpp" \
    "$CA/ControlAllocationSequentialDesaturation.cpp" "$TARGET_DIR/firmware/librotormix.a" -o "$BIN"
"$BIN" check

VARIANTS=(px4_airmode0 px4_airmode1 px4_airmode2 rotormix_const rotormix_kappa rotormix_3calls_const rotormix_3calls_kappa)
declare -A INSTR
if command -v valgrind >/dev/null 2>&1; then
    echo "== instructions per call (callgrind; (Ir(5120 calls) - Ir(1024 calls)) / 4096, minus the harness loop)"
    collected() { # variant set calls
        valgrind --tool=callgrind --callgrind-out-file=/dev/null "$BIN" count "$1" "$2" "$3" 2>&1 >/dev/null |
            sed -n 's/.*Collected : \([0-9]*\).*/\1/p'
    }
    per_call() { awk -v a="$(collected "$1" "$2" 1024)" -v b="$(collected "$1" "$2" 5120)" 'BEGIN { printf "%.1f", (b - a) / 4096 }'; }
    for set in unsat sat; do
        loop=$(per_call noop "$set")
        for v in "${VARIANTS[@]}"; do
            INSTR[$set/$v]=$(awk -v g="$(per_call "$v" "$set")" -v l="$loop" 'BEGIN { printf "%.0f", g - l }')
        done
    done
else
    echo "NOTICE: valgrind not found: instruction counts SKIPPED (apt-get install valgrind)"
fi

echo "== time per call ($REPS repetitions x $CALLS calls per variant and set, variants interleaved per repetition)"
PIN=()
PINNED="not pinned (no taskset)"
if command -v taskset >/dev/null 2>&1; then PIN=(taskset -c "$CPU"); PINNED="pinned to CPU $CPU"; fi
"${PIN[@]}" "$BIN" time "$REPS" "$CALLS" > "$TMP/time.txt"
head -n 1 "$TMP/time.txt"

CPU_NAME=$(lscpu 2>/dev/null | sed -n 's/^Model name: *//p' | head -n 1)
echo
echo "CPU: ${CPU_NAME:-unknown} ($(nproc) CPUs), $PINNED; load average $(cut -d' ' -f1-3 /proc/loadavg) (other jobs share the machine)"
printf '%-6s %-24s %12s %9s %13s %10s\n' set variant "instr/call" "ns/call" "instr/PX4-AM1" "ns/PX4-AM1"
for set in unsat sat; do
    base_i="${INSTR[$set/px4_airmode1]:-}"
    base_t=$(awk -v s="$set" '$1 == "time" && $2 == s && $3 == "px4_airmode1" { print $4 }' "$TMP/time.txt")
    for v in "${VARIANTS[@]}"; do
        t=$(awk -v s="$set" -v v="$v" '$1 == "time" && $2 == s && $3 == v { print $4 }' "$TMP/time.txt")
        i="${INSTR[$set/$v]:-}"
        ri=$([ -n "$i" ] && awk -v a="$i" -v b="$base_i" 'BEGIN { printf "%.2f", a / b }' || echo -)
        rt=$(awk -v a="$t" -v b="$base_t" 'BEGIN { printf "%.2f", a / b }')
        printf '%-6s %-24s %12s %9s %13s %10s\n' "$set" "$v" "${i:--}" "$t" "$ri" "$rt"
    done
done
