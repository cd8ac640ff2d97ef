#!/usr/bin/env bash
# A generated fleet diagnosed in one batch: throughput, memory, broken logs as error rows, and a
# rerun that does nothing. The numbers in docs/fleet.md ("Measured") come from this script.
#
#   scripts/fleet-bench.sh [DIR]        # default DIR: /tmp/rotormix-fleet (about 2.3 GB of CSV)
#   JOBS=1 scripts/fleet-bench.sh       # one diagnosis thread (default: every core)
#
# The fleet: 170 `rotormix conceal` cases (seeds 1..170, one effect drawn per case, clean and
# vibrating noise alternating) in ten vehicle folders, 20 copies of the PX4 SITL ULog fixture, and
# 10 broken logs (empty, truncated and garbage ULogs; CSVs with a missing column, `;` separators, a
# NaN time, no model beside them, a corrupted timestamp, too short, a model with a negative mass).
# Prints the first run's wall time, CPU time and peak memory (GNU time), the table counts, and the
# rerun's.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
DIR="${1:-/tmp/rotormix-fleet}"
IN="$DIR/in"
OUT="$DIR/out"
ULOG="$ROOT/tool/tests/fixtures/ulog/sample_px4_events.ulg"
command -v /usr/bin/time >/dev/null 2>&1 || { echo "fleet-bench.sh: needs GNU time (/usr/bin/time)"; exit 1; }

cargo build --release -q -p rotormix-tool --manifest-path "$ROOT/Cargo.toml"
R="$ROOT/target/release/rotormix"

if [ ! -f "$IN/.complete" ]; then
    rm -rf "$IN"
    mkdir -p "$IN"
    for seed in $(seq 1 170); do
        noise=clean; [ $((seed % 2)) = 0 ] && noise=vibrating
        "$R" conceal --seed "$seed" --noise "$noise" --out "$IN/vehicle$((seed % 10))/case$seed" >/dev/null
    done
    mkdir -p "$IN/sitl" "$IN/broken"
    for i in $(seq 1 20); do cp "$ULOG" "$IN/sitl/flight$i.ulg"; done
    B="$IN/broken"
    CASE="$IN/vehicle1/case1"
    : > "$B/empty.ulg"
    head -c 4000 "$ULOG" > "$B/truncated.ulg"
    head -c 100000 /dev/urandom > "$B/garbage.ulg"
    mk() { mkdir -p "$B/$1"; cp "$CASE/nominal.toml" "$B/$1/nominal.toml"; }
    mk missing_column; cut -d, -f1-5,7- "$CASE/recording.csv" > "$B/missing_column/recording.csv"
    mk semicolon; tr ',' ';' < "$CASE/recording.csv" > "$B/semicolon/recording.csv"
    mk nan_time; awk -F, -v OFS=, 'NR == 1000 { $1 = "nan" } { print }' "$CASE/recording.csv" > "$B/nan_time/recording.csv"
    mkdir -p "$B/no_model"; cp "$CASE/recording.csv" "$B/no_model/recording.csv"
    mk time_jump; awk -F, -v OFS=, 'NR == 2000 { $1 = "1e308" } { print }' "$CASE/recording.csv" > "$B/time_jump/recording.csv"
    mk too_short; head -n 300 "$CASE/recording.csv" > "$B/too_short/recording.csv"
    mkdir -p "$B/negative_mass"; cp "$CASE/recording.csv" "$B/negative_mass/recording.csv"
    sed 's/^mass = .*/mass = -0.5/' "$CASE/nominal.toml" > "$B/negative_mass/nominal.toml"
    touch "$IN/.complete"
fi
FLIGHTS=$(find "$IN" \( -name '*.ulg' -o -name '*.csv' \) | wc -l)
echo "fleet: $FLIGHTS logs, $(du -sh "$IN" | cut -f1) in $IN"

rm -rf "$OUT"
JOBS_ARG=()
[ -n "${JOBS:-}" ] && JOBS_ARG=(--jobs "$JOBS")
echo "load before the run: $(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/time -f 'first run: wall %e s, user %U s, sys %S s, peak RSS %M kB' "$R" fleet "$IN" --out "$OUT" "${JOBS_ARG[@]}" 2>&1 | tail -n 4
echo "load after the run: $(cut -d' ' -f1-3 /proc/loadavg)"
rows() { echo $(( $(wc -l < "$1") - 1 )); }
echo "flights.csv: $(rows "$OUT/flights.csv") rows, errors.csv: $(rows "$OUT/errors.csv") rows, findings.csv: $(rows "$OUT/findings.csv") rows, trends: $(ls "$OUT/trends" | wc -l) files"
/usr/bin/time -f 'rerun: wall %e s, user %U s, sys %S s, peak RSS %M kB' "$R" fleet "$IN" --out "$OUT" "${JOBS_ARG[@]}" 2>&1 | tail -n 3
