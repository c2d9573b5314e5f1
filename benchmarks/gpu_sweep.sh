#!/usr/bin/env bash
# One GPU call: camera bin with both kernels, the 250-trial sweep, the MJX trial benchmark at batch 1024,
# and optionally the same sweep with tracking.radius=9.
# Usage: OUT=DIR [STAGES="camera sweep bench1024 sweep_r9"] [LIMIT=585] bash benchmarks/gpu_sweep.sh
# (needs mujoco-mjx; the default stages take ~7 min on an H100). Everything lands in DIR/gpu_sweep.tgz,
# re-packed after each stage, so a run cut short still leaves the stages that finished.
set -u
OUT=${OUT:-runs/gpu_sweep}; mkdir -p "$OUT"
STAGES=${STAGES:-camera sweep bench1024}
for stage in $STAGES; do  # refuse a typo before any GPU time is spent
  case $stage in camera|sweep|sweep_r9|bench1024) ;; *) echo "unknown stage $stage (camera sweep bench1024 sweep_r9)" >&2; exit 2 ;; esac
done
W=$(mktemp -d)
export PYTHONUNBUFFERED=1
T0=$(date +%s)
left() {  # seconds left of LIMIT less $1, at least 1 (timeout 0 would mean no limit)
  local s=$(( ${LIMIT:-585} - ($(date +%s) - T0) - ${1:-0} )); echo $(( s > 1 ? s : 1 ))
}
pack() { tar czf "$OUT/gpu_sweep.tgz" -C "$W" .; }
sweep() {  # name, extra args: the 250-trial sweep of docs/reproduction.md
  local name=$1; shift
  /usr/bin/time -f 'wall %e s' timeout $(left 10) python3 -m neurojax trials --n 250 --target random \
    --seed 0 --backend mjx --rig full --time-limit 30 --chunk 250 --no-energy --out "$W/$name" "$@" \
    > "$W/$name.log" 2>&1
  tail -12 "$W/$name.log"
}
for stage in $STAGES; do
  echo "== $stage at $(( $(date +%s) - T0 )) s"
  case $stage in
    camera)
      for b in 256 1024; do for k in pallas xla; do
        timeout 100 python3 benchmarks/bench_camera.py --batch $b --reps 5 --kernel $k \
          > "$W/cam_${k}_$b.json" 2> "$W/cam_${k}_$b.err"
        tail -1 "$W/cam_${k}_$b.json"
      done; done ;;
    sweep) sweep tr250 ;;
    sweep_r9) sweep tr250_r9 --set tracking.radius=9 ;;
    bench1024)
      timeout $(left) python3 benchmarks/bench_trials.py --backend mjx --batch 1024 --steps 200 --rig full \
        > "$W/trials_1024.json" 2> "$W/trials_1024.err"
      tail -1 "$W/trials_1024.json" ;;
  esac
  pack
done
