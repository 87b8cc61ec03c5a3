#!/bin/bash
# block 110-139: committed gait and force on the jobs whose capacity at the plan was below 1.3 N/N
cd /work/main
while [ "$(wc -l < out/s12/cap110.jsonl 2>/dev/null || echo 0)" -lt 180 ]; do sleep 10; done
J=$(python3 -c "
import json
rows=[json.loads(l) for l in open('out/s12/cap110.jsonl')]
print(' '.join(f\"{r['object']}:{r['seed']}\" for r in rows if r['current'] is not None and r['current']<1.3))")
echo $J > out/s12/gated110.txt
bash docs/scripts/adaptation_s11/run2.sh out/s12/g110_committed.jsonl '{}' '{}' $J
COND=force bash docs/scripts/adaptation_s11/run2.sh out/s12/f110.jsonl '{}' '{}' $J
echo done > out/s12/block110.done
