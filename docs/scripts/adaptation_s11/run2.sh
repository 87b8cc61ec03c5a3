#!/bin/bash
# run2.sh OUT SUPJSON SEARCHJSON pairs...  (env COND) -> two processes, then OUT = OUT.a + OUT.b
OUT=$1; SUP=$2; SEARCH=$3; shift 3; P=($@)
A=(); B=()
for i in "${!P[@]}"; do if (( i % 2 == 0 )); then A+=("${P[$i]}"); else B+=("${P[$i]}"); fi; done
cd /work/main && . .venv/bin/activate
python docs/scripts/adaptation_s11/batch.py $OUT.a "$SUP" "$SEARCH" "${A[@]}" > $OUT.a.log 2>&1 &
python docs/scripts/adaptation_s11/batch.py $OUT.b "$SUP" "$SEARCH" "${B[@]}" > $OUT.b.log 2>&1 &
wait
cat $OUT.a $OUT.b > $OUT
