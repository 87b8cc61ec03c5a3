import json, sys, numpy as np
from scipy import stats
rows=[json.loads(l) for l in open('out/weight_s7_15/weight_runs.jsonl')]
d={(r['object'],r['condition'],r['seed']):r['weight_held_kg']*1000 for r in rows}
jm=[d[(o,'gait',s)]-d[(o,'force',s)] for o in ('jug','milk') for s in range(15)]
print('jug/milk gait-force in s7_15: max abs', max(abs(x) for x in jm))
OBJ=('rivella','bottle1','bottle2','spray','jug','milk')
for path in sys.argv[1:]:
    v={(r['object'],r['seed']):r for r in map(json.loads, open(path))}
    seeds=sorted({s for _,s in v})
    per=[]
    for s in seeds:
        per.append(sum(v[(o,s)]['held_g']-d[(o,'force',s)] for o in OBJ if (o,s) in v)/6)  # absent objects: gait = force
    per=np.array(per); n=len(per)
    half=stats.t.ppf(0.975,n-1)*per.std(ddof=1)/np.sqrt(n)
    gaited=[r for r in v.values() if r['gaits']>0]
    by={o: np.mean([v[(o,s)]['held_g']-d[(o,'force',s)] for s in seeds if (o,s) in v]) for o in OBJ if any((o,s) in v for s in seeds)}
    print(f"{path}: n={len(v)} runs, paired mean {per.mean():+.1f} g (t95 {per.mean()-half:+.1f}..{per.mean()+half:+.1f}); gaited runs {len(gaited)}; per object", {o: round(x,1) for o,x in by.items()})
