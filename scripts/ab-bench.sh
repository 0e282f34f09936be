#!/usr/bin/env bash
# A/B speed comparison: runs two variants of `dfibsph bench` alternately on this machine
# and prints each run's particle-steps/s, the ratio B/A of each adjacent pair, and the
# median ratio with its spread (smallest and largest pair ratio). The ratio, not an
# absolute figure, is the result; keep the machine otherwise idle while it runs.
#
#   scripts/ab-bench.sh [--rounds N] [--rev GIT_REV] [-- BENCH_ARGS...]
#
# Without --rev: A is `--backend reference`, B is `--backend fast`, both from this
# checkout's release build. With --rev: A is the given git revision (built in a
# temporary worktree), B is this checkout, both with their default backend.
# BENCH_ARGS go to both (default: --dx 0.04 --threads 2 --steps 20). DFIBSPH_BIN names
# an already built binary for this checkout, DFIBSPH_REV_BIN one already built from the
# revision given with --rev.
set -euo pipefail
cd "$(dirname "$0")/.."
rounds=5
rev=""
while [[ $# -gt 0 ]]; do
  case "$1" in
    --rounds) rounds="$2"; shift 2 ;;
    --rev) rev="$2"; shift 2 ;;
    --) shift; break ;;
    *) echo "unknown option $1" >&2; exit 2 ;;
  esac
done
args=("$@")
[[ ${#args[@]} -gt 0 ]] || args=(--dx 0.04 --threads 2 --steps 20)

# DFIBSPH_BIN: use this binary for this checkout instead of building it
if [[ -n "${DFIBSPH_BIN:-}" ]]; then
  b_bin="$DFIBSPH_BIN"
else
  cargo build --release -q -p dfibsph-cli
  b_bin="$PWD/target/release/dfibsph"
fi
if [[ -n "$rev" ]]; then
  if [[ -n "${DFIBSPH_REV_BIN:-}" ]]; then
    a_bin="$DFIBSPH_REV_BIN"
  else
    wt="$(mktemp -d)"
    trap 'git worktree remove --force "$wt" >/dev/null 2>&1 || true' EXIT
    git worktree add -q --detach "$wt" "$rev"
    (cd "$wt" && cargo build --release -q -p dfibsph-cli --target-dir "$PWD/../ab-target-$(basename "$wt")")
    a_bin="$(dirname "$wt")/ab-target-$(basename "$wt")/release/dfibsph"
  fi
  a_cmd=("$a_bin" bench "${args[@]}")
  b_cmd=("$b_bin" bench "${args[@]}")
  a_name="$rev"; b_name="this checkout"
else
  a_cmd=("$b_bin" bench "${args[@]}" --backend reference)
  b_cmd=("$b_bin" bench "${args[@]}" --backend fast)
  a_name="reference"; b_name="fast"
fi

rate() { "$@" | awk '/^particle-steps\/s:/ {print $2}'; }
echo "A = $a_name, B = $b_name, bench ${args[*]}, $rounds rounds"
ratios=()
for r in $(seq 1 "$rounds"); do
  a=$(rate "${a_cmd[@]}")
  b=$(rate "${b_cmd[@]}")
  q=$(awk -v a="$a" -v b="$b" 'BEGIN {printf "%.3f", b / a}')
  ratios+=("$q")
  echo "round $r: A $a  B $b  B/A $q"
done
printf '%s\n' "${ratios[@]}" | sort -g | awk '{v[NR] = $1} END {
  m = (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2
  printf "ratio B/A: median %.3f, spread %.3f to %.3f over %d rounds\n", m, v[1], v[NR], NR
}'
