#!/usr/bin/env bash
# Reproduces the numbers of docs/validation.md. Runs two cases at a time with one thread
# each (results do not depend on the thread count).
# Usage: bash cases/validation/run-all.sh [OUTDIR]   (default runs/validation)
set -uo pipefail
cd "$(dirname "$0")/../.."
out=${1:-runs/validation}
cargo build --release || exit 1
run() {
  local c=$1 f=cases/validation/$1.toml
  [ -f "$f" ] || f=cases/$1.toml
  [ -f "$out/$c/summary.json" ] && return 0
  ./target/release/dfibsph run "$f" --out "$out/$c" --threads 1 > "$out/$c.log" 2>&1 || echo "$c: run failed (status $?)"
}
mkdir -p "$out"
( run dutsch-kc5-dx0.05; run dutsch-kc5-large-dx0.05 ) &
( run dutsch-kc5; run wang-kc1-beta20; run wang-kc1-beta20-dx0.025 ) &
wait
