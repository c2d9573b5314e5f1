#!/usr/bin/env bash
# Train and evaluate classifier variants side by side on one GPU (how the shipped weights were made).
# Usage: OUT=DIR bash benchmarks/train_classifier_gpu.sh     (needs flax/optax; ~9 min on an H100)
# Senses the training scenes and both held-out seeds once into /tmp/c, trains three variants in
# parallel (each stopped by a time guard, keeping its last per-epoch checkpoint), then evaluates each
# on held-out seed 1 (validation, for choosing) and seed 0 (test, for reporting).
set -u
OUT=${OUT:-runs/cls_gpu}; mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
T0=$(date +%s)
gen() {  # $1 = bins
python3 - "$1" <<'PY'
import sys, time
from neurojax.classifier import config, train
b = sys.argv[1]
for s in (0, 1):
    t = time.time()
    cfg = config.load_config(None, ['train.cache_dir="/tmp/c"', f"eval.seed={s}", f"data.bins={b}"])
    train.make_test_data(cfg); print("bins", b, "test seed", s, time.time() - t, flush=True)
t = time.time(); train.make_train_data(cfg); print("bins", b, "train", time.time() - t, flush=True)
PY
}
gen 16 > "$OUT/data16.log" 2>&1 &
gen 24 > "$OUT/data24.log" 2>&1 &
wait
export XLA_PYTHON_CLIENT_MEM_FRACTION=0.3
run() {  # name, extra train-classifier arguments...
  v=$1; shift
  timeout $(( 470 - ($(date +%s) - T0) )) python3 -m neurojax.cli train-classifier --cache /tmp/c --out "$OUT/cls$v.npz" "$@" > "$OUT/train$v.log" 2>&1
  for s in 1 0; do
    python3 -m neurojax.cli eval-classifier --cache /tmp/c --weights "$OUT/cls$v.npz" --seed $s --out "$OUT/eval${v}_seed$s" \
      $(printf -- '%s\n' "$@" | grep -e 'data.bins' | sed 's/^/--set /') > "$OUT/eval${v}_seed$s.log" 2>&1
  done
}
run V1 --epochs 45 &
run V2 --epochs 45 --set train.true_rate=0.8 --set train.false_rate=0.05 &
run V3 --epochs 45 --set data.bins=24 &
wait
grep -h '"accuracy_fixed"' "$OUT"/eval*/summary.json
