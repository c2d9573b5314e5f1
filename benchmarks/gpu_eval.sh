#!/usr/bin/env bash
# The paper-comparison runs on evaluation seeds, on one GPU (MJX physics, full rig), in stages:
#   eval250    neurojax trials --n 250 --target random --seed 1000000 --backend mjx --rig full --chunk 250
#              --no-energy (the paper's 250 trials; the default 60 s per trial, the paper's "about a minute")
#   reproduce  neurojax reproduce --seed 1000000 --seeds 50         (home pose, 50 seeds per target)
#   repeat     eval250 again: its records.csv must equal the first run's
#   chunk125   eval250 at --chunk 125: its records.csv must equal the first run's
#   determinism  eval250 twice with XLA's deterministic GPU ops off (XLA_FLAGS=--xla_gpu_deterministic_ops=false;
#              the neurojax command turns them on): their records.csv differ; their wall times beside
#              eval250's and repeat's (same call) give the flag's cost
#   parts      benchmarks/determinism_parts.py (64 trials, 150 steps) with and without the flag: which
#              part of the step (camera + DVS, pipeline, physics) differs from the same inputs (give it a
#              call of its own: each mode compiles its four programs anew)
#   harvest    in-loop classifier data on development seeds: neurojax harvest --n 512 --seed 0 (training)
#              and --n 128 --seed 200000 (test), full rig, 30 s; packed apart in harvest.tgz
#   inloop     after harvest: fine-tune the shipped classifier on the harvested training views (the
#              recipe of docs/classifier.md "In-loop views"), score it and the shipped weights on the test
#              harvest, and run 128 closed-loop trials with it (seeds 300000, as ablate's `paper`)
#   envtest    tests/test_env.py (the MJX environment, stacked scan points) on the GPU
#   tune       neurojax tune --mode robot on development seeds (16 seeds x 4 targets = 64 trials per point,
#              30 s, 8 points per generation as one vmapped program, held-out seeds 800000.., 32 x 4) over
#              the servo's keys of TUNE_SPACE; resumes the folder TUNE_FROM (a previous call's tune/) if given,
#              so a tune longer than one call goes on where it stopped (at a later commit too, if the sources,
#              configs and weights are those the folder recorded, or TUNE_ALLOW_CHANGE=1: meta.json's `resumed`
#              records each resume's provenance); TUNE_GENERATIONS may differ from the folder's (go on, or
#              stop earlier); writes tune/tuned.toml
#   ablate     the circuits the paper does not have, each turned off, 128 trials each on development
#              seeds (--seed 300000, full rig, 30 s): variants named in ABLATE (default: all six); an entry
#              NAME:KEY=VALUE,KEY=VALUE runs those config values as variant NAME
#   insertion  eval250 with the insertion phase inside the MJX step: --insertion --set 'insertion.opening="plug"'
#              'insertion.policy="spiking"' (the spiking actor searches up to 30 s after the first contact)
#   insbackends benchmarks/insertion_backends.py on the landings of docs/results/insertion_dev64 (development
#              seeds): the spiking actor's search native against MJX from the same landings, all in one batch;
#              per-step tips and pushes in insertion_backends_1.npz; INS_VARIANTS="SET...;SET..." runs each
#              setting's extra --set (the first on both backends, the rest on MJX alone), as _1, _2, ...;
#              INS_RECORDS: other development records than insertion_dev64's; INS_MJX_ONLY=1: every setting on MJX alone
#   es         neurojax train-insertion-actor --es --backend mjx on the landings of docs/results/insertion_dev64 (development
#              seeds): the shipped actor fine-tuned by evolution strategies on MJX insertion episodes, [es] of
#              configs/insertion_actor.toml plus ES_SET (extra --set values); es/insertion_actor.npz (the best
#              centre after each generation, also copied to runs/es_insertion_actor.npz for the stages after it)
#              and its checkpoint; ES_SECONDS caps the stage's time
#   profile    benchmarks/profile_step.py --batch 1024: each part of the closed-loop step (camera + DVS,
#              pipeline, physics, whole step, a 100-step rollout, reset): compile time, run time, roofline
# CONFIG=FILE runs eval250, insertion, ablate, repeat, chunk125, reproduce and tune with that pipeline config (--config).
# EVAL_TUNED=1: the stages after tune run with the tune's tune/tuned.toml instead.
# Usage: OUT=DIR [STAGES="eval250 reproduce"] [CONFIG=configs/tuned.toml] [LIMIT=585] bash benchmarks/gpu_eval.sh
# Each stage gets what is left of LIMIT less 15 s; SIGKILL follows its SIGTERM after 10 s (the CLI's
# KeyboardInterrupt waits for the running XLA program), so the call ends inside LIMIT with the finished stages packed.
# Needs mujoco and mujoco-mjx 4.1 importable (wheels in .whl/ are installed to /tmp/site if present).
# Outputs: DIR/gpu_eval.tgz (re-packed after each stage: each stage's console log and outputs); the JAX
# persistent compilation cache lives in /tmp/jaxcache, so later stages show the warm start-up time.
set -u
OUT=${OUT:-runs/gpu_eval}; mkdir -p "$OUT"
STAGES=${STAGES:-eval250 reproduce}
for stage in $STAGES; do
  case $stage in eval250|reproduce|repeat|chunk125|determinism|parts|harvest|inloop|envtest|ablate|tune|profile|insertion|insbackends|es) ;; *) echo "unknown stage $stage" >&2; exit 2 ;; esac
done
source "$(dirname "$0")/device_env.sh"
W=$(mktemp -d); T0=$(date +%s)
CFG=(); [ -n "${CONFIG:-}" ] && CFG=(--config "$CONFIG")
left() { local s=$(( ${LIMIT:-585} - ($(date +%s) - T0) - ${1:-0} )); echo $(( s > 1 ? s : 1 )); }
pack() {
  tar czf "$OUT/gpu_eval.tgz" --exclude='./harvest_*' -C "$W" .
  if ls -d "$W"/harvest_* > /dev/null 2>&1; then (cd "$W" && tar czf "$OUT/harvest.tgz" harvest_*); fi
}
python3 -c "import jax, mujoco; from mujoco import mjx; print('jax', jax.__version__, jax.devices(), 'mujoco', mujoco.__version__)"
trials() {  # name, extra args
  local name=$1; shift
  /usr/bin/time -f "$name wall %e s" timeout -k 10 $(left 15) python3 -m neurojax trials --n 250 --target random \
    --seed 1000000 --backend mjx --rig full --chunk 250 --no-energy --out "$W/$name" "${CFG[@]}" "$@" \
    > "$W/$name.log" 2>&1
  tail -22 "$W/$name.log"
}
same_code() {  # does the run recorded in meta.json $1 have today's sources, configs and weights?
  python3 - "$1" <<'PY'
import json, sys
from neurojax.experiments import provenance as p
old = json.load(open(sys.argv[1]))["provenance"]
now = {"source_sha256": p.source_sha256(), "classifier_weights_sha256": p.sha256_file("neurojax/data/classifier.npz"),
       "config_sha256": {k: p.sha256_file(k) for k in old["config_sha256"]}}
sys.exit(0 if all(old.get(k) == v for k, v in now.items()) else 1)
PY
}
same() {  # the records of two runs, cell for cell: run $1 against ${2:-eval250}
  local ref=${2:-eval250}
  cmp -s "$W/$ref/records.csv" "$W/$1/records.csv" && echo "$1: records.csv identical to $ref" \
    || echo "$1: records.csv DIFFERS from $ref ($(diff "$W/$ref/records.csv" "$W/$1/records.csv" | grep -c '^<') rows)"
}
for stage in $STAGES; do
  echo "== $stage at $(( $(date +%s) - T0 )) s"
  case $stage in
    eval250) trials eval250 ;;
    insertion) trials insertion --insertion --set 'insertion.opening="plug"' 'insertion.policy="spiking"' ;;
    insbackends)
      IFS=';' read -ra vs <<< "${INS_VARIANTS:-}"; [ ${#vs[@]} -eq 0 ] && vs=("")
      i=0
      for v in "${vs[@]}"; do   # the first setting on both backends, the others on MJX alone
        i=$((i + 1)); [ $i -gt 1 ] || [ -n "${INS_MJX_ONLY:-}" ] && only=(--mjx-only) || only=()
        /usr/bin/time -f "insbackends_$i wall %e s" timeout -k 10 $(left 15) python3 benchmarks/insertion_backends.py \
          ${INS_RECORDS:-docs/results/insertion_dev64/records.csv} --set 'insertion.opening="plug"' 'insertion.policy="spiking"' $v \
          "${only[@]}" --batch 64 --out "$W/insertion_backends_$i.json" --traces "$W/insertion_backends_$i.npz" \
          > "$W/insbackends_$i.log" 2>&1
        tail -30 "$W/insbackends_$i.log"; pack
      done ;;
    es)
      mkdir -p "$W/es"
      t=$(left 15); [ "${ES_SECONDS:-0}" -gt 0 ] && [ "$ES_SECONDS" -lt "$t" ] && t=$ES_SECONDS
      /usr/bin/time -f "es wall %e s" timeout -k 10 $t python3 -m neurojax train-insertion-actor \
        docs/results/insertion_dev64/records.csv --es --backend mjx --set 'insertion.opening="plug"' ${ES_SET:-} \
        --out "$W/es/insertion_actor.npz" > "$W/es.log" 2>&1
      mkdir -p runs && cp "$W/es/insertion_actor.npz" runs/es_insertion_actor.npz 2>/dev/null
      tail -30 "$W/es.log" ;;
    repeat) trials repeat; same repeat ;;
    chunk125) trials chunk125 --chunk 125; same chunk125 ;;
    determinism)
      XLA_FLAGS="${XLA_FLAGS:-} --xla_gpu_deterministic_ops=false" trials nondet1
      XLA_FLAGS="${XLA_FLAGS:-} --xla_gpu_deterministic_ops=false" trials nondet2
      same nondet2 nondet1 ;;
    parts)
      for f in deterministic default; do   # the flag's run first, each given at most half of what is left
        [ $f = deterministic ] && x="${XLA_FLAGS:-} --xla_gpu_deterministic_ops=true" || x="${XLA_FLAGS:-}"
        [ $f = deterministic ] && t=$(( $(left 15) / 2 )) || t=$(left 15)
        XLA_FLAGS="$x" /usr/bin/time -f "parts_$f wall %e s" timeout -k 10 $t python3 benchmarks/determinism_parts.py \
          --n 64 --steps 150 --out "$W/parts_$f.json" > "$W/parts_$f.log" 2>&1
        tail -3 "$W/parts_$f.log"; cat "$W/parts_$f.json" 2>/dev/null | tr -d ' \n'; echo
      done ;;
    harvest)
      for h in "train 512 0" "test 128 200000"; do set -- $h
        /usr/bin/time -f "harvest_$1 wall %e s" timeout -k 10 $(left 15) python3 -m neurojax harvest --n $2 --seed $3 \
          --target random --backend mjx --rig full --time-limit 30 --chunk $2 --out "$W/harvest_$1" \
          > "$W/harvest_$1.log" 2>&1
        tail -3 "$W/harvest_$1.log"
      done ;;
    inloop)
      if [ ! -d "$W/harvest_train" ] || [ ! -d "$W/harvest_test" ]; then
        echo "inloop needs the harvest stage before it in the same STAGES"; continue
      fi
      /usr/bin/time -f "inloop_train wall %e s" timeout -k 10 $(left 15) python3 -m neurojax train-classifier \
        --harvest "$W/harvest_train" --val-fraction 0.2 --synthetic 2000 --epochs 10 --set data.bins=8 \
        train.lr=3e-4 train.lr_final=3e-4 'train.init_weights="neurojax/data/classifier.npz"' \
        --out "$W/inloop.npz" > "$W/inloop_train.log" 2>&1
      tail -3 "$W/inloop_train.log"
      for w in shipped inloop; do
        [ $w = inloop ] && set -- --weights "$W/inloop.npz" || set --
        timeout -k 10 $(left 15) python3 -m neurojax eval-classifier --harvest "$W/harvest_test" --set data.bins=16 \
          --out "$W/inloop_eval_$w" "$@" > "$W/inloop_eval_$w.log" 2>&1
        tail -1 "$W/inloop_eval_$w.log"
      done
      /usr/bin/time -f "inloop_trials wall %e s" timeout -k 10 $(left 15) python3 -m neurojax trials --n 128 --target random \
        --seed 300000 --backend mjx --rig full --time-limit 30 --chunk 128 --no-energy --out "$W/inloop_trials" \
        --set "classifier.weights=\"$W/inloop.npz\"" > "$W/inloop_trials.log" 2>&1
      tail -8 "$W/inloop_trials.log" ;;
    ablate)
      for v in ${ABLATE:-paper no_memory_commit no_latch_y no_latch no_tracking no_eb2_extra}; do
        case $v in
          paper) set -- ;;
          no_memory_commit) set -- --set memory.from_cod=0 memory.from_selective=8 ;;
          no_latch_y) set -- --set actor.latch_to_y=0 ;;
          no_latch) set -- --set actor.latch_weight=0 ;;
          no_tracking) set -- --set tracking.period=0 ;;
          no_eb2_extra) set -- --set nsm.eb2_self=0 nsm.eb2_to_cod=0 nsm.eb2_to_memory=0 nsm.eb2_to_selective=0 ;;
          *:*) IFS=',' read -ra kv <<< "${v#*:}"; set -- --set "${kv[@]}"; v=${v%%:*} ;;
          *) echo "unknown ablation $v" >&2; continue ;;
        esac
        /usr/bin/time -f "ablate_$v wall %e s" timeout -k 10 $(left 15) python3 -m neurojax trials --n 128 --target random \
          --seed 300000 --backend mjx --rig full --time-limit 30 --chunk 128 --no-energy --out "$W/ablate_$v" "${CFG[@]}" "$@" \
          > "$W/ablate_$v.log" 2>&1
        tail -8 "$W/ablate_$v.log"
      done ;;
    tune)
      if [ -n "${TUNE_FROM:-}" ]; then cp -r "$TUNE_FROM" "$W/tune"; set -- --resume
        # only the commit differs, or TUNE_ALLOW_CHANGE=1 says the source change leaves the trials as they were
        { same_code "$W/tune/meta.json" || [ "${TUNE_ALLOW_CHANGE:-0}" = 1 ]; } && set -- "$@" --allow-provenance-change
      else set --; fi
      for k in ${TUNE_SPACE:-actor.neuron.vth=40:100 actor.from_selective=2:8 tracking.to_selective=2:12 \
                inhibitor.to_selective=-40:-8 selective.input_weight=4:16 memory.to_selective=-15:-1}; do
        set -- "$@" --space "$k"
      done
      /usr/bin/time -f "tune wall %e s" timeout -k 10 $(left 15) python3 -m neurojax tune --mode robot --backend mjx \
        --rig full --time-limit 30 --trials 16 --seed 700000 --targets all --heldout-trials 32 \
        --heldout-seed 800000 --generations ${TUNE_GENERATIONS:-4} --popsize 8 --sigma0 0.15 --tune-seed 1 \
        --out "$W/tune" "${CFG[@]}" "$@" > "$W/tune.log" 2>&1
      tail -25 "$W/tune.log"
      if [ "${EVAL_TUNED:-0}" = 1 ] && [ -f "$W/tune/tuned.toml" ]; then CFG=(--config "$W/tune/tuned.toml"); fi ;;
    profile)
      /usr/bin/time -f "profile wall %e s" timeout -k 10 $(left 15) python3 benchmarks/profile_step.py --batch 1024 \
        --out "$W/profile_step.json" > "$W/profile.log" 2>&1
      grep -v '^ ' "$W/profile.log" | tail -9 ;;
    envtest)
      timeout -k 10 $(left 15) python3 -m pytest -q tests/test_env.py -p no:cacheprovider > "$W/envtest.log" 2>&1
      tail -5 "$W/envtest.log" ;;
    reproduce)
      /usr/bin/time -f "reproduce wall %e s" timeout -k 10 $(left 15) python3 -m neurojax reproduce --seed 1000000 \
        --seeds 50 --steps 400 --batch 50 --out "$W/reproduce_eval" "${CFG[@]}" > "$W/reproduce.log" 2>&1
      tail -14 "$W/reproduce.log" ;;
  esac
  pack
done
echo "done at $(( $(date +%s) - T0 )) s"
