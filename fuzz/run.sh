#!/usr/bin/env bash
# Long fuzzing campaigns (nightly + cargo-fuzz: `cargo install cargo-fuzz`).
# Usage: fuzz/run.sh [RUNS] [TARGET...]   (default 1 000 000 executions of each of number_table, bvh_header
# and bvh_roundtrip; the corpora are kept in fuzz/corpus/<target>).
set -euo pipefail
cd "$(dirname "$0")"
runs="${1:-1000000}"
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(number_table bvh_header bvh_roundtrip)
mkdir -p corpus/number_table corpus/bvh_header corpus/bvh_roundtrip
# Seeds: small valid tables (rows, columns, first line as the first three bytes).
printf '\x02\x03\x01 1 2 3\n4 5 6\n' > corpus/number_table/seed-valid
printf '\x01\x02\x07 1e308 -0\r\n' > corpus/number_table/seed-crlf
printf '\x02\x02\x01 1 2\n3 nan\n' > corpus/number_table/seed-nan
# Numbers as motion capture writes them: the parser's fast path and its edges.
printf '\x01\x06\x01 -1.499010 93.109400 5.1072e-06 -0.000000 9007199254740993 1E+22\n' > corpus/number_table/seed-mocap
# BVH seeds: the head of a recorded take (three frames), a two-channel and a one-channel skeleton.
for target in bvh_header bvh_roundtrip; do
    python3 - "corpus/$target" <<'PY'
import pathlib, re, sys
out = pathlib.Path(sys.argv[1])
take = pathlib.Path("../tests/data/dataset-1_bye_normal_001.bvh").read_text()
head, motion = take.split("MOTION", 1)
lines = motion.strip().splitlines()
(out / "seed-take").write_text(head + "MOTION\nFrames: 3\n" + lines[1] + "\n" + "\n".join(lines[2:5]) + "\n")
(out / "seed-two-channels").write_text(
    "HIERARCHY\nROOT Hips\n{\n OFFSET 0 1 2\n CHANNELS 3 Xposition Xrotation Zrotation\n"
    " JOINT Knee\n {\n  OFFSET 0 -1 0\n  CHANNELS 1 Xrotation\n  End Site\n  {\n   OFFSET 0 -1 0\n  }\n }\n}\n"
    "MOTION\nFrames: 2\nFrame Time: 0.0333333\n1.5 120 -179.99 45\n-0 90 90 -90\n"
)
PY
done
for target in "${targets[@]}"; do
    max_len=4096
    [ "$target" = number_table ] || max_len=16384  # a recorded take's header is about 7 kB
    cargo +nightly fuzz run "$target" "corpus/$target" -- -runs="$runs" -max_len="$max_len" -rss_limit_mb=2048
done
