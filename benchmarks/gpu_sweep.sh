#!/usr/bin/env bash
# One GPU call: time the camera bin with both kernels, then run the 250-trial sweep with the faster one.
# Usage: OUT=DIR bash benchmarks/gpu_sweep.sh   (needs mujoco-mjx; ~8 min on an H100, LIMIT caps the sweep's seconds)
set -u
OUT=${OUT:-runs/gpu_sweep}; mkdir -p "$OUT"
export PYTHONUNBUFFERED=1
T0=$(date +%s)
for k in pallas xla; do
  timeout 100 python3 benchmarks/bench_camera.py --batch 256 --reps 5 --kernel $k > "$OUT/cam_$k.json" 2> "$OUT/cam_$k.err"
  tail -1 "$OUT/cam_$k.json"
done
K=$(python3 - "$OUT" <<'PY'
import json, sys
fps = {}
for k in ("xla", "pallas"):  # a tie (both failed) keeps xla
    try:
        fps[k] = json.loads(open(f"{sys.argv[1]}/cam_{k}.json").read().split("\n")[-2])["frames_per_s"]
    except (OSError, ValueError, IndexError, KeyError):
        fps[k] = 0
print(max(fps, key=fps.get))
PY
)
export NEUROJAX_CAMERA_KERNEL=$K; echo "kernel=$K after $(( $(date +%s) - T0 )) s"
/usr/bin/time -f 'wall %e s' timeout $(( ${LIMIT:-585} - ($(date +%s) - T0) )) python3 -m neurojax.cli trials --n 250 \
  --target random --seed 0 --backend mjx --rig full --time-limit 30 --chunk 250 --no-energy --out "$OUT/tr250" \
  > "$OUT/tr250.log" 2>&1
tail -32 "$OUT/tr250.log"
