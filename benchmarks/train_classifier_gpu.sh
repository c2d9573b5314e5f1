#!/usr/bin/env bash
# Train and evaluate classifier runs side by side on one GPU (the recipe of the shipped weights).
# Usage: OUT=DIR [BUDGET=440] bash benchmarks/train_classifier_gpu.sh   (needs flax/optax; ~8 min on an H100)
# Senses the training scenes and both held-out seeds once into /tmp/c, then trains W1 (fresh init, the
# default 45-epoch schedule: the shipped file is its epoch-42 checkpoint) and W2 (a fine-tune of the
# weights in the package; for the shipped file those were the gate-7 weights of commit efcb43c) in parallel, each
# stopped by the time guard with its last per-epoch checkpoint kept, and evaluates each on held-out seed 1 (validation) and seed 0 (test).
# Everything lands in DIR/cls.tgz too, one file to copy back.
set -u
OUT=${OUT:-runs/cls_gpu}; mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
T0=$(date +%s)
python3 - <<'PY' > "$OUT/data.log" 2>&1
import time
from neurojax.experiments.classifier import config, train
for s in (0, 1):
    t = time.time()
    cfg = config.load_config(None, ['train.cache_dir="/tmp/c"', f"eval.seed={s}"])
    train.make_test_data(cfg); print("test seed", s, time.time() - t, flush=True)
t = time.time(); train.make_train_data(cfg); print("train", time.time() - t, flush=True)
PY
export XLA_PYTHON_CLIENT_MEM_FRACTION=0.4
run() {  # name, extra train-classifier arguments...
  v=$1; shift
  timeout $(( ${BUDGET:-440} - ($(date +%s) - T0) )) python3 -m neurojax train-classifier --cache /tmp/c \
    --out "$OUT/cls$v.npz" "$@" > "$OUT/train$v.log" 2>&1
  for s in 1 0; do
    python3 -m neurojax eval-classifier --cache /tmp/c --weights "$OUT/cls$v.npz" --seed $s \
      --out "$OUT/ev$v$s" > "$OUT/ev$v$s.log" 2>&1
  done
}
run W1 --epochs 45 &
run W2 --epochs 16 --set 'train.init_weights="neurojax/data/classifier.npz"' --set train.lr=3e-4 &
wait
tar czf "$OUT/cls.tgz" -C "$OUT" --exclude cls.tgz .
for f in "$OUT"/ev*/summary.json; do echo "$f"; grep -h '"accuracy_fixed"' "$f"; done
