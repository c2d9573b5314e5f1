#!/usr/bin/env bash
# One GPU call: camera bin with both kernels, the 250-trial sweep, the MJX trial benchmark at batch 1024.
# Usage: OUT=DIR bash benchmarks/gpu_sweep.sh   (needs mujoco-mjx; ~7 min on an H100; LIMIT caps the seconds)
# Everything lands in DIR/gpu_sweep.tgz, re-packed after each stage: the device tool returns at most
# 8 files per call, and a call cut short still returns the stages that finished.
set -u
OUT=${OUT:-runs/gpu_sweep}; mkdir -p "$OUT"
W=$(mktemp -d)
export PYTHONUNBUFFERED=1
T0=$(date +%s)
left() {  # seconds left of LIMIT less $1, at least 1 (timeout 0 would mean no limit)
  local s=$(( ${LIMIT:-585} - ($(date +%s) - T0) - ${1:-0} )); echo $(( s > 1 ? s : 1 ))
}
pack() { tar czf "$OUT/gpu_sweep.tgz" -C "$W" .; }
for b in 256 1024; do
  for k in pallas xla; do
    timeout 100 python3 benchmarks/bench_camera.py --batch $b --reps 5 --kernel $k > "$W/cam_${k}_$b.json" 2> "$W/cam_${k}_$b.err"
    tail -1 "$W/cam_${k}_$b.json"
  done
done
pack
/usr/bin/time -f 'wall %e s' timeout $(left 180) python3 -m neurojax.cli trials --n 250 --target random --seed 0 \
  --backend mjx --rig full --time-limit 30 --chunk 250 --no-energy --out "$W/tr250" > "$W/tr250.log" 2>&1
tail -12 "$W/tr250.log"
pack
timeout $(left) python3 benchmarks/bench_trials.py --backend mjx --batch 1024 --steps 200 --rig full \
  > "$W/trials_1024.json" 2> "$W/trials_1024.err"
tail -1 "$W/trials_1024.json"
pack
