#!/usr/bin/env bash
# Long fuzzing campaign of the number-table parser (nightly + cargo-fuzz: `cargo install cargo-fuzz`).
# Usage: fuzz/run.sh [RUNS]   (default 1 000 000 executions; the corpus is kept in fuzz/corpus/number_table).
set -euo pipefail
cd "$(dirname "$0")"
runs="${1:-1000000}"
mkdir -p corpus/number_table
# Seeds: small valid tables (rows, columns, first line as the first three bytes).
printf '\x02\x03\x01 1 2 3\n4 5 6\n' > corpus/number_table/seed-valid
printf '\x01\x02\x07 1e308 -0\r\n' > corpus/number_table/seed-crlf
printf '\x02\x02\x01 1 2\n3 nan\n' > corpus/number_table/seed-nan
# Numbers as motion capture writes them: the parser's fast path and its edges.
printf '\x01\x06\x01 -1.499010 93.109400 5.1072e-06 -0.000000 9007199254740993 1E+22\n' > corpus/number_table/seed-mocap
cargo +nightly fuzz run number_table corpus/number_table -- -runs="$runs" -max_len=4096 -rss_limit_mb=2048
