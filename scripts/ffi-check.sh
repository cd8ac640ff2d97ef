#!/usr/bin/env bash
# Everything CI checks for the C side of rotormix (issue 3). Run from anywhere; exits non-zero on
# the first failure. Needs: cargo, cbindgen 0.29.4 on PATH, gcc, g++, readelf; optional: valgrind,
# the thumbv7em-none-eabihf target, nightly + cargo-fuzz (each skipped with a notice if missing).
#
#   1. header freshness      cbindgen regenerates include/rotormix.h into a temp file; must match
#   2. firmware archive      the firmware/ crate: no_std staticlib with its panic handler
#   3. panic check           link fails if rotormix_panic_is_reachable is referenced
#   4. freestanding link     gcc -nostdlib -static, only memcpy/memset/memmove/memcmp supplied
#   5. thumbv7em-none-eabihf build + rust-lld link + code size
#   6. C99 and C++14 tests   against Rust-computed expectations; C test under valgrind and ASan/UBSan
#   7. PX4 sketch            compiled against stand-in headers, linked and started
#   8. fuzz target builds    opt-in (ROTORMIX_FUZZ_BUILD=1 / ROTORMIX_FUZZ_SECONDS=N), needs nightly + cargo-fuzz
set -euo pipefail

ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
TMP="$(mktemp -d)"
trap 'rm -rf "$TMP"' EXIT
FIRMWARE_BUILD=(cargo build -p rotormix-firmware --profile firmware)
THUMB=thumbv7em-none-eabihf

step() { printf '\n== %s\n' "$*"; }
fail() { printf 'ffi-check: FAILED: %s\n' "$*" >&2; exit 1; }
section_size() { # <elf> <section>: size in bytes (0 if absent)
    local hex
    hex=$(readelf -SW "$1" | sed -n "s/^ *\[ *[0-9]*\] $2 \{1,\}[A-Z_]\{1,\} \{1,\}[0-9a-f]\{1,\} [0-9a-f]\{1,\} \([0-9a-f]\{1,\}\) .*/\1/p" | head -n 1)
    echo $((16#${hex:-0}))
}
exported_symbols() { # <archive>: the rotormix_ functions it defines
    readelf -sW "$1" 2>/dev/null | awk '$5 == "GLOBAL" && $7 != "UND" && $8 ~ /^rotormix_/ { print $8 }' | sort -u
}

step "1. header freshness (cbindgen $(cbindgen --version 2>/dev/null || echo MISSING))"
command -v cbindgen >/dev/null || fail "cbindgen not on PATH (cargo install cbindgen --locked --version 0.29.4)"
cbindgen --quiet --config cbindgen.toml --output "$TMP/rotormix.h" src/ffi/mod.rs
if ! diff -u include/rotormix.h "$TMP/rotormix.h"; then
    fail "include/rotormix.h is stale: regenerate with cbindgen --config cbindgen.toml --output include/rotormix.h src/ffi/mod.rs"
fi
echo "include/rotormix.h is up to date"

step "2. firmware archive (host): ${FIRMWARE_BUILD[*]}"
"${FIRMWARE_BUILD[@]}"
ARCHIVE="$TARGET_DIR/firmware/librotormix.a"
[ -f "$ARCHIVE" ] || fail "no archive at $ARCHIVE"
exported_symbols "$ARCHIVE" > "$TMP/exported"
grep -oE '\brotormix_[a-z0-9_]+\(' include/rotormix.h | tr -d '(' | grep -v '^rotormix_panic_is_reachable$' | sort -u > "$TMP/declared"
if ! diff -u "$TMP/declared" "$TMP/exported"; then
    fail "the header's functions and the archive's exported functions differ"
fi
echo "$(wc -l < "$TMP/exported") functions declared in the header and exported by the archive"

step "3+4. panic check and freestanding link (gcc -nostdlib -static, memcpy/memset/memmove/memcmp stubs only)"
gcc -O1 -ffreestanding -fno-builtin -c tests/c/freestanding_stubs.c -o "$TMP/stubs.o"
UNDEF_FLAGS=()
while read -r sym; do UNDEF_FLAGS+=("-Wl,-u,$sym"); done < "$TMP/exported"
if ! gcc -nostdlib -static -Wl,--gc-sections -Wl,-e,rotormix_pipeline_step "${UNDEF_FLAGS[@]}" \
    "$TMP/stubs.o" "$ARCHIVE" -o "$TMP/freestanding.elf" 2> "$TMP/link.log"; then
    cat "$TMP/link.log" >&2
    if grep -q rotormix_panic_is_reachable "$TMP/link.log"; then
        fail "panic check: a panic path survives optimisation in the exported functions (see the callers above)"
    fi
    fail "freestanding link: the archive needs symbols beyond memcpy/memset/memmove/memcmp"
fi
X86_TEXT=$(section_size "$TMP/freestanding.elf" .text)
X86_RODATA=$(section_size "$TMP/freestanding.elf" .rodata)
echo "no reachable panic; no undefined symbol"
echo "x86_64 code size, all $(wc -l < "$TMP/exported") exported functions linked: .text $X86_TEXT B, .rodata $X86_RODATA B"

step "5. $THUMB (Cortex-M4F) build and rust-lld link"
if ! rustup target list --installed 2>/dev/null | grep -qx "$THUMB"; then
    rustup target add "$THUMB" >/dev/null 2>&1 || true
fi
if rustup target list --installed 2>/dev/null | grep -qx "$THUMB"; then
    "${FIRMWARE_BUILD[@]}" --target "$THUMB"
    THUMB_ARCHIVE="$TARGET_DIR/$THUMB/firmware/librotormix.a"
    HOST=$(rustc -vV | sed -n 's/^host: //p')
    LLD="$(rustc --print sysroot)/lib/rustlib/$HOST/bin/rust-lld"
    [ -x "$LLD" ] || fail "rust-lld not found at $LLD"
    exported_symbols "$THUMB_ARCHIVE" > "$TMP/thumb_exported"
    diff -q "$TMP/exported" "$TMP/thumb_exported" >/dev/null || fail "the $THUMB archive exports different functions"
    THUMB_UNDEF=()
    while read -r sym; do THUMB_UNDEF+=("-u" "$sym"); done < "$TMP/thumb_exported"
    # No memcpy stubs: compiler_builtins supplies them on bare-metal targets.
    "$LLD" -flavor gnu --gc-sections -e rotormix_pipeline_step "${THUMB_UNDEF[@]}" "$THUMB_ARCHIVE" \
        -o "$TMP/thumb_all.elf" 2> "$TMP/thumb_link.log" || { cat "$TMP/thumb_link.log" >&2; fail "$THUMB link (panic or undefined symbol)"; }
    "$LLD" -flavor gnu --gc-sections -e rotormix_pipeline_step -u rotormix_pipeline_init -u rotormix_pipeline_step \
        "$THUMB_ARCHIVE" -o "$TMP/thumb_pipeline.elf" || fail "$THUMB pipeline-only link"
    echo "$THUMB code size, all exported functions: .text $(section_size "$TMP/thumb_all.elf" .text) B, .rodata $(section_size "$TMP/thumb_all.elf" .rodata) B"
    echo "$THUMB code size, pipeline init + step only: .text $(section_size "$TMP/thumb_pipeline.elf" .text) B, .rodata $(section_size "$TMP/thumb_pipeline.elf" .rodata) B"
else
    echo "NOTICE: target $THUMB is not installed and 'rustup target add $THUMB' failed: Cortex-M4F build SKIPPED"
fi

step "6. C99 and C++14 tests (expected values from the Rust core: cargo run --example ffi_expected --features ffi)"
cargo run -q --example ffi_expected --features ffi > "$TMP/expected.h"
INC=(-Iinclude -Itests/c -I"$TMP")
run_test() { # <name> <binary> [runner...]: requires exit 0 and a closing "N passed, 0 failed"
    local name=$1 bin=$2; shift 2
    "$@" "$bin" > "$TMP/$name.out" || { cat "$TMP/$name.out"; fail "$name"; }
    cat "$TMP/$name.out"
    tail -n 1 "$TMP/$name.out" | grep -qE '^[0-9]+ passed, 0 failed$' || fail "$name: no '<N> passed, 0 failed' line"
}
gcc -std=c99 -Wall -Wextra -Werror -pedantic "${INC[@]}" tests/c/test_c.c "$ARCHIVE" -lm -o "$TMP/test_c"
run_test "C99 test" "$TMP/test_c"
g++ -std=c++14 -Wall -Wextra -Werror "${INC[@]}" tests/c/test_cpp.cpp "$ARCHIVE" -lm -o "$TMP/test_cpp"
run_test "C++14 test" "$TMP/test_cpp"
if command -v valgrind >/dev/null; then
    run_test "C99 test under valgrind" "$TMP/test_c" valgrind -q --error-exitcode=3 --leak-check=full
else
    echo "NOTICE: valgrind not installed: valgrind run SKIPPED (ASan/UBSan run below)"
fi
gcc -std=c99 -Wall -Wextra -Werror -pedantic -g -fsanitize=address,undefined -fno-sanitize-recover=all \
    "${INC[@]}" tests/c/test_c.c "$ARCHIVE" -lm -o "$TMP/test_c_asan"
run_test "C99 test under ASan+UBSan" "$TMP/test_c_asan"

step "7. PX4 sketch (stand-in headers: compiles and starts; PX4 itself is not built)"
PX4=examples/px4
g++ -std=c++14 -Wall -Wextra -Werror -I"$PX4/stubs" -Iinclude "$PX4/RotormixRateControl.cpp" "$PX4/smoke_main.cpp" \
    "$ARCHIVE" -lm -o "$TMP/px4_smoke"
"$TMP/px4_smoke" || fail "PX4 sketch smoke run"

step "8. fuzz target build"
# A cold build of the fuzz target takes minutes (sanitizer-instrumented dependencies), so it is
# opt-in: ROTORMIX_FUZZ_BUILD=1 builds it, ROTORMIX_FUZZ_SECONDS=N also runs it for N seconds.
if [ -z "${ROTORMIX_FUZZ_BUILD:-}${ROTORMIX_FUZZ_SECONDS:-}" ]; then
    echo "NOTICE: fuzz build SKIPPED (set ROTORMIX_FUZZ_BUILD=1 or ROTORMIX_FUZZ_SECONDS=30)"
elif cargo +nightly --version >/dev/null 2>&1 && cargo +nightly fuzz --version >/dev/null 2>&1; then
    (cd fuzz && cargo +nightly fuzz build -O)
    if [ -n "${ROTORMIX_FUZZ_SECONDS:-}" ]; then
        # One target at a time; the file readers with their seeds and a per-input time limit.
        (cd fuzz && cargo +nightly fuzz run -O pipeline -- -max_total_time="$ROTORMIX_FUZZ_SECONDS")
        for t in recording_csv model_toml ulog_convert stand_import; do
            (cd fuzz && mkdir -p "corpus/$t" && cargo +nightly fuzz run -O "$t" "corpus/$t" "seeds/$t" -- \
                -max_total_time="$ROTORMIX_FUZZ_SECONDS" -timeout=10 -max_len=65536)
        done
    fi
else
    echo "NOTICE: nightly toolchain or cargo-fuzz missing: fuzz build SKIPPED (cargo install cargo-fuzz)"
fi

printf '\nffi-check: all C-side checks passed\n'
