#!/bin/bash
# run2.sh OUT SUPJSON "pairs..."  (env GAIN, COND) -> two processes, OUT.a / OUT.b jsonl, then cat to OUT
OUT=$1; SUP=$2; shift 2; P=($@)
A=(); B=()
for i in "${!P[@]}"; do if (( i % 2 == 0 )); then A+=("${P[$i]}"); else B+=("${P[$i]}"); fi; done
cd /work/main && . .venv/bin/activate
python docs/scripts/adaptation_s9/batch.py $OUT.a "$SUP" "${A[@]}" > $OUT.a.log 2>&1 &
python docs/scripts/adaptation_s9/batch.py $OUT.b "$SUP" "${B[@]}" > $OUT.b.log 2>&1 &
wait
cat $OUT.a $OUT.b > $OUT
