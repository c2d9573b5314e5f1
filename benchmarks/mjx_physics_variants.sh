# The shipped spiking insertion actor's 30 s searches on MJX (arm alone) from held-out development landings,
# once per physics setting: which solver or step setting takes MJX's single-step force spikes away.
# Usage: OUT=DIR [RECORDS=...] [LIMIT=560] bash benchmarks/mjx_physics_variants.sh "SET ..." "SET ..."
# Each setting: `neurojax train-insertion-actor RECORDS --es --backend mjx --init neurojax/data/insertion_actor.npz
# --set 'insertion.opening="plug"' es.generations=1 es.pairs=1 es.horizon_s=30 SET...` (generation 1's centre
# line is the shipped actor's score); logs in DIR/variant_N.log.
set -u
OUT=${OUT:-runs/mjx_physics}; mkdir -p "$OUT"
RECORDS=${RECORDS:-docs/results/classifier_inloop/seeds500000/records.csv}
source "$(dirname "$0")/device_env.sh"
T0=$(date +%s); i=0
for v in "$@"; do
  i=$((i + 1)); left=$(( ${LIMIT:-560} - ($(date +%s) - T0) - 10 )); [ $left -lt 30 ] && break
  echo "== variant $i: $v"
  /usr/bin/time -f "variant $i wall %e s" timeout -k 5 $left python3 -m neurojax train-insertion-actor "$RECORDS" --es \
    --backend mjx --init neurojax/data/insertion_actor.npz --set 'insertion.opening="plug"' es.generations=1 es.pairs=1 \
    es.horizon_s=30 $v --out "$OUT/variant_$i.npz" > "$OUT/variant_$i.log" 2>&1
  tail -4 "$OUT/variant_$i.log"
done
