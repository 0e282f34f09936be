#!/usr/bin/env bash
# Collect a study directory (`dfibsph study --collect`, which draws each finished case's
# figures from its snapshots), copy it without what only a running or resumed case needs
# (the checkpoints) and without the particle snapshots, then rebuild its study.csv, report.md
# and figures there with `dfibsph study --collect`. The copy is small enough to keep under
# version control, and `--collect` on it gives the same report again (the vorticity
# figures, which need the snapshots, are kept as they are).
#
#   scripts/archive-study.sh STUDY.toml FROM_DIR TO_DIR [STUDY OPTIONS...]
#
# The options after TO_DIR go to each `dfibsph study --collect`: those the study was run
# with that change its cases (`--dx 0.1`); without them `--collect` warns that the cases
# finished with other settings (exit 3).
# Only finished cases (those with a summary.json) are copied; copying again adds the cases
# that have finished since. DFIBSPH_BIN names the binary (default: target/release/dfibsph).
set -euo pipefail
if [ $# -lt 3 ]; then
    echo "usage: $0 STUDY.toml FROM_DIR TO_DIR [STUDY OPTIONS...]" >&2
    exit 2
fi
study=$1 from=$2 to=$3
shift 3
bin=${DFIBSPH_BIN:-target/release/dfibsph}
[ -f "$from/study.json" ] || { echo "$from: no study.json (not a study directory)" >&2; exit 2; }
# --collect exits 3 when some cases have not finished: the report covers those that have
collect() { "$bin" study "$study" --out "$1" --collect "${@:2}" || [ $? -eq 3 ]; }
collect "$from" "$@"
mkdir -p "$to/cases" "$to/runs" "$to/figures/cases"
cp "$from/study.json" "$to/"
cp "$from"/cases/*.toml "$to/cases/"
copied=0
for run in "$from"/runs/*/; do
    name=$(basename "$run")
    [ -f "$run/summary.json" ] || continue
    mkdir -p "$to/runs/$name"
    for f in "$run"*; do
        case $(basename "$f") in
            checkpoint*.bin) ;;
            *) [ -f "$f" ] && cp -p "$f" "$to/runs/$name/" ;;
        esac
    done
    for fig in "$from"/figures/cases/"$name"-*.png; do
        [ -f "$fig" ] && cp "$fig" "$to/figures/cases/"
    done
    copied=$((copied + 1))
done
echo "$copied finished case(s) copied to $to"
collect "$to" "$@"
