#!/usr/bin/env bash
# Runs the cases of docs/validation.md in the default configuration (the shipped case
# files as they are; rows of other configurations there are single runs with the keys
# they name changed). Two cases at a time with one thread each (results do not depend on
# the thread count). The longest, dutsch-kc5-dx0.025-cell9, is about 7e9 particle-steps
# (under 2 hours with 2 threads on an idle 2-core machine, some 3.5 hours on the one
# thread it gets here). Run again, it skips the finished cases and continues the others
# from their checkpoints. Summaries in OUTDIR/NAME/summary.json; then, for example,
#   ./target/release/dfibsph plot cycle OUTDIR/dutsch-kc5 --reference cases/validation/dutsch1998_kc5_re100_inline_force.csv
# Usage: bash cases/validation/run-all.sh [OUTDIR]   (default runs/validation)
set -uo pipefail
cd "$(dirname "$0")/../.."
out=${1:-runs/validation}
cargo build --release || exit 1
mkdir -p "$out"
run() {
  local c=$1 f=${2:-cases/validation/$1.toml}
  [ -f "$f" ] || f=cases/$1.toml
  [ -f "$out/$c/summary.json" ] && return 0
  ./target/release/dfibsph run "$f" --out "$out/$c" --threads 1 --resume >> "$out/$c.log" 2>&1 || echo "$c: run failed (status $?)"
}
# The cell-size check at dx = 0.1 D: the quick case over 4 periods (last 2 analysed) in
# periodic cells of 6, 9 and 12 D.
cell_case() {
  local l=$1 c
  c=$(awk "BEGIN { print $l / 2 }")
  sed -e "s/^length = 6$/length = $l/" -e "s/^height = 6$/height = $l/" \
      -e "s/^center = \[3, 3\]$/center = [$c, $c]/" \
      -e "s/^periods = 2$/periods = 4/" -e "s/^analysis_periods = 1$/analysis_periods = 2/" \
      -e "s/^name = \"dutsch-kc5-quick\"$/name = \"cell-size-dx0.1-L$l\"/" \
      cases/dutsch-kc5-quick.toml > "$out/cell-size-dx0.1-L$l.toml"
}
for l in 6 9 12; do cell_case $l; done
( run dutsch-kc5-dx0.025-cell9; run dutsch-kc5-dx0.025; run dutsch-kc5-dx0.05; run dutsch-kc5-large-dx0.05 ) &
( run dutsch-kc5; run dutsch-kc5-cell6; run dutsch-kc5-cell12; run wang-kc1-beta20; run wang-kc1-beta20-dx0.025
  for l in 6 9 12; do run cell-size-dx0.1-L$l "$out/cell-size-dx0.1-L$l.toml"; done ) &
wait
