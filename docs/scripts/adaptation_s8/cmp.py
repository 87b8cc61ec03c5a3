import json, sys, numpy as np
rows=[json.loads(l) for l in open('out/weight_s7_15/weight_runs.jsonl')]
d={(r['object'],r['condition'],r['seed']):r for r in rows}
for path in sys.argv[1:]:
    v=[json.loads(l) for l in open(path)]
    diffs=[]; old=[]
    for r in v:
        f=d[(r['object'],'force',r['seed'])]['weight_held_kg']*1000
        g0=d[(r['object'],'gait',r['seed'])]['weight_held_kg']*1000
        diffs.append(r['held_g']-f); old.append(g0-f)
    n=len(v)
    print(f"{path}: n={n} sum diff vs force {sum(diffs):+.0f} g (old gait {sum(old):+.0f}); implied mean-over-objects diff {sum(diffs)/90:+.1f} g; gained {sum(x>0 for x in diffs)} lost {sum(x<0 for x in diffs)}")
    if '-v' in sys.argv[0:1] or True:
        print('   ', ' '.join(f"{r['object'][:3]}{r['seed']}:{x:+.0f}({r['reason'][:4]},{r['gaits']})" for r,x in zip(v,diffs)))
