#!/usr/bin/env bash
# The pipeline step on an emulated Cortex-M4F (QEMU netduinoplus2 = STM32F405, the PX4FMU's MCU):
# instructions per call, and (CYCLES=1) a cycle estimate from the dynamic instruction mix.
#
#   scripts/m4.sh            # instruction counts (a few seconds)
#   CYCLES=1 scripts/m4.sh   # plus the cycle estimate (single-stepped trace, several minutes)
#   QUICK=1 CYCLES=1 scripts/m4.sh   # only Algorithm 1 with its mix, hover and fig9 (shorter)
#
# Skips with a notice (exit 0) when the thumbv7em-none-eabihf target or qemu-system-arm is missing.
set -euo pipefail
cd "$(dirname "$0")/../m4"
TARGET=thumbv7em-none-eabihf

skip() { echo "m4.sh: $1; skipping the Cortex-M4F measurement."; exit 0; }
if command -v rustup >/dev/null 2>&1; then
    rustup target list --installed 2>/dev/null | grep -qx "$TARGET" || skip "rust target $TARGET not installed (rustup target add $TARGET)"
fi
command -v qemu-system-arm >/dev/null 2>&1 || skip "qemu-system-arm not found (Debian: apt-get install qemu-system-arm)"
qemu-system-arm -machine help | grep -q '^netduinoplus2' || skip "this QEMU has no netduinoplus2 board"

QEMU=(qemu-system-arm -M netduinoplus2 -nographic -monitor none -serial none
      -semihosting-config enable=on,target=native)

FEATURES=()
TRACE_FEATURES=trace
QUICKARG=()
DEFAULT_MIX=pipeline/step/hover
if [ "${QUICK:-0}" = 1 ]; then
    FEATURES=(--features quick)
    TRACE_FEATURES="trace quick"
    QUICKARG=(--quick)
    DEFAULT_MIX=algorithm1/mix3_and_saturation/hover
fi
cargo build --release --quiet "${FEATURES[@]}"
ELF=target/$TARGET/release/rotormix-m4
# -icount shift=0: every guest instruction advances the virtual clock by exactly 1 ns; SysTick
# runs on that clock, so its ticks are instructions times a constant the firmware calibrates.
timeout 300 "${QEMU[@]}" -icount shift=0 -kernel "$ELF"

if [ "${CYCLES:-0}" = 1 ]; then
    command -v llvm-objdump >/dev/null 2>&1 && command -v llvm-nm >/dev/null 2>&1 || skip "llvm-objdump or llvm-nm not found (needed for the cycle estimate)"
    cargo build --release --quiet --features "$TRACE_FEATURES" --target-dir target/trace
    TELF=target/trace/$TARGET/release/rotormix-m4
    FIFO=$(mktemp -u /tmp/rotormix-m4-trace.XXXXXX)
    mkfifo "$FIFO"
    trap 'rm -f "$FIFO"' EXIT
    # One instruction per translation block and no block chaining: the exec log lists every
    # executed instruction's address. It is streamed through a FIFO (about 30 million lines).
    python3 ../scripts/m4_cycles.py "${QUICKARG[@]}" "$TELF" "$FIFO" "${MIX:-$DEFAULT_MIX}" &
    PARSER=$!
    # Only code a kernel can run is logged: the f64 model building of the setup (software floating
    # point, most of the executed instructions) is left out of the log (-dfilter address ranges).
    DFILTER=$(python3 ../scripts/m4_cycles.py --dfilter "$TELF")
    timeout 1800 "${QEMU[@]}" -singlestep -d exec,nochain -dfilter "$DFILTER" -D "$FIFO" -kernel "$TELF" >/dev/null
    wait "$PARSER"
fi
