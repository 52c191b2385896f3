#!/usr/bin/env bash
# One worker of the v3 study (README.md, "How the runs are made"). Start two, one per core:
#
#   nohup results/study-v3/queue.sh results/study-v3/runs.json > runs/study-v3/worker-0.log 2>&1 &
#   nohup results/study-v3/queue.sh results/study-v3/runs.json > runs/study-v3/worker-1.log 2>&1 &
#
# from the checkout's root, with the study's worktree at $TREE (default ../study-v3-tree, the
# pinned commit with its extension built in). Each worker takes the next run of the file that no
# live worker holds (an flock on /tmp/study-v3-claims/NAME.lock, dropped when its worker dies,
# so a restarted worker takes its run back; the run folder's own lock keeps two trainers off
# one run anyway) and, per run:
#   1. trains (or resumes) it to 1,000, 2,000 and 3,000 episodes, keeping the policy of each
#      stage in at-E/policy.pt (a raised target resumes bit for bit);
#   2. scores each kept policy on the 500 test scenarios of evaluation seed 0 (at-E/test-eval-s0-n500.json);
#   3. touches ROOT/NAME/.scored.
# Everything is idempotent: a worker restarted after a kill resumes where the run stopped.
set -euo pipefail
FILE=${1:?usage: queue.sh RUNS.json [STAGES...]}
shift
if [ $# -gt 0 ]; then STAGES=("$@"); else STAGES=(1000 2000 3000); fi
ROOT=${ROOT:-$PWD/runs/study-v3}
TREE=${TREE:-$PWD/../study-v3-tree}
PY=${PY:-$PWD/.venv/bin/python}
CLAIMS=/tmp/study-v3-claims
SETTINGS=(benchmark=v3 hidden=128 precision=fp32 update_path=fused eval_every=50 eval_episodes=100)
export PYTHONPATH=$TREE/python OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
mkdir -p "$ROOT" "$CLAIMS"
test -f "$TREE/python/qcsac/__init__.py" || { echo "queue.sh: no study worktree at $TREE" >&2; exit 2; }

oracle_demos() {  # the oracle-course arm's demonstrations, made once from the pinned commit
  local out=data/study-v3/oracle-demos-200-s0-v3.npz
  [ -f "$out" ] || "$PY" -m qcsac.oracle.demos --episodes 200 --seed 0 --threads 1 --benchmark v3 \
    --out "$out" --json data/study-v3/oracle-demos-200-s0-v3.json
}

n=$("$PY" -c 'import json,sys; print(len(json.load(open(sys.argv[1]))))' "$FILE")
for ((i = 0; i < n; i++)); do
  one=$(mktemp /tmp/study-v3-run-XXXX.json)
  "$PY" -c 'import json,sys; print(json.dumps([json.load(open(sys.argv[1]))[int(sys.argv[2])]]))' "$FILE" "$i" >"$one"
  name=$("$PY" -m qcsac.sweep --root "$ROOT" --file "$one" --set "${SETTINGS[@]}" episodes=3000 --dry-run | awk '{print $1}')
  exec 9>"$CLAIMS/$name.lock"
  flock -n 9 || { exec 9>&-; rm -f "$one"; continue; }  # a live worker has it
  [ -f "$ROOT/$name/.scored" ] && { exec 9>&-; rm -f "$one"; continue; }
  grep -q oracle-demos "$one" && oracle_demos
  echo "$(date -u +%FT%TZ) $name: start"
  for e in "${STAGES[@]}"; do
    "$PY" -m qcsac.sweep --root "$ROOT" --file "$one" --set "${SETTINGS[@]}" episodes="$e" --workers 1 --progress-every 600
    done_=$("$PY" -c 'import json,sys; print(json.load(open(sys.argv[1]))["episodes"])' "$ROOT/$name/summary.json")
    if [ ! -f "$ROOT/$name/at-$e/policy.pt" ]; then
      [ "$done_" = "$e" ] || { echo "$name: at $done_ episodes, its $e-episode policy was not kept" >&2; exit 1; }
      # Copied whole or not at all: the next stage overwrites policy.pt at its first checkpoint.
      mkdir -p "$ROOT/$name/at-$e" && cp "$ROOT/$name/policy.pt" "$ROOT/$name/at-$e/policy.pt.part"
      mv "$ROOT/$name/at-$e/policy.pt.part" "$ROOT/$name/at-$e/policy.pt"
    fi
    echo "$(date -u +%FT%TZ) $name: $e episodes"
  done
  for e in "${STAGES[@]}"; do
    score=$ROOT/$name/at-$e/test-eval-s0-n500.json
    [ -f "$score" ] && continue
    "$PY" -m qcsac.evaluate "$ROOT/$name/at-$e/policy.pt" --episodes 500 --seed 0 --threads 1 --json "$score.part" >/dev/null
    # The CPU matters to the returns, not the outcomes (docs/learners.md): say which scored it.
    "$PY" - "$score.part" "$e" <<'EOF'
import json, sys
from qcsac.learn.hardware import capability
path, episodes = sys.argv[1], int(sys.argv[2])
score = json.load(open(path))
cpu = {k: v for k, v in capability().items() if k in ("cpu", "torch_cpu_capability")}
json.dump(score | {"run_episodes": episodes, "scored_on": cpu}, open(path, "w"), indent=2)
EOF
    mv "$score.part" "$score"
  done
  touch "$ROOT/$name/.scored"
  echo "$(date -u +%FT%TZ) $name: scored"
  rm -f "$one"
  exec 9>&-
done
