#!/usr/bin/env bash
# Copies a scored run's small files from runs/study-v3/NAME into results/study-v3/runs/NAME
# (README.md, "How the runs are made"): never checkpoints, replay buffers or TensorBoard.
# The 3,000-episode score is also the run folder's own test score, as qcsac.study reads it.
set -euo pipefail
ROOT=${ROOT:-$PWD/runs/study-v3}
for name in "$@"; do
  src=$ROOT/$name dst=results/study-v3/runs/$name
  [ -f "$src/.scored" ] || { echo "harvest.sh: $name is not scored yet" >&2; exit 2; }
  mkdir -p "$dst"
  cp "$src"/{config.json,metrics.csv,eval.jsonl,train.log,summary.json,policy.pt} "$dst"/
  for stage in "$src"/at-*; do
    mkdir -p "$dst/$(basename "$stage")" && cp "$stage"/{policy.pt,test-eval-s0-n500.json} "$dst/$(basename "$stage")"/
  done
  last=$(ls -d "$src"/at-* | sort -t- -k2 -n | tail -1)
  cmp -s "$last/policy.pt" "$src/policy.pt" || { echo "harvest.sh: $name: policy.pt is not $last's" >&2; exit 1; }
  cp "$last/test-eval-s0-n500.json" "$dst/test-eval-s0-n500.json"
  echo "$name -> $dst"
done
