#!/usr/bin/env bash
# The GPU backend's figures on a machine with a GPU, in one run: the adapter, the speed of
# the paper's case at dx = 0.04 D (`dfibsph bench --backend gpu`, with the host-device
# bytes per step), and the quick validation case on the GPU against the fast CPU backend
# (scripts/compare-runs.py: C_d(t) rms difference, c_d and c_i of every fit).
#
#   scripts/gpu-check.sh [OUT_DIR]      (default OUT_DIR: runs/gpu-check)
#
# DFIBSPH_BIN names an already built binary (else `cargo build --release` here).
# GPU_CHECK_STEPS sets the bench's steps (default 200).
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-runs/gpu-check}"
steps="${GPU_CHECK_STEPS:-200}"
bin="${DFIBSPH_BIN:-}"
if [[ -z "$bin" ]]; then
  cargo build --release --quiet
  bin=target/release/dfibsph
fi
mkdir -p "$out"
echo "== bench, paper case, dx = 0.04 D, gpu"
"$bin" bench --dx 0.04 --steps "$steps" --backend gpu 2>&1 | tee "$out/bench-gpu.txt"
echo "== bench, paper case, dx = 0.02 D, gpu"
"$bin" bench --dx 0.02 --steps "$steps" --backend gpu 2>&1 | tee "$out/bench-gpu-dx0.02.txt"
for b in fast gpu; do
  echo "== quick validation case, $b"
  rm -rf "$out/quick-$b"
  "$bin" run cases/dutsch-kc5-quick.toml --out "$out/quick-$b" --backend "$b" 2>&1 | tail -3
done
echo "== quick validation case, gpu against fast"
python3 scripts/compare-runs.py "$out/quick-fast" "$out/quick-gpu" | tee "$out/compare.txt"
