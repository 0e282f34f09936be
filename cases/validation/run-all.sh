#!/usr/bin/env bash
# Reproduces the numbers of docs/validation.md (one after another; each run uses every core).
# Usage: bash cases/validation/run-all.sh [OUTDIR]   (default runs/validation)
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-runs/validation}
cargo build --release
for c in dutsch-kc5-dx0.05 dutsch-kc5 dutsch-kc5-large-dx0.05 dutsch-kc5-dx0.025; do
  f=cases/validation/$c.toml; [ -f "$f" ] || f=cases/$c.toml
  [ -f "$out/$c/summary.json" ] && continue
  ./target/release/dfibsph run "$f" --out "$out/$c"
done
