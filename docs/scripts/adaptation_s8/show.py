import sys, pickle, numpy as np
rec = pickle.load(open(sys.argv[1], 'rb'))
t0, t1 = float(sys.argv[2]), float(sys.argv[3])
step = int(sys.argv[4]) if len(sys.argv) > 4 else 5
tac = rec.tactile.reshape(len(rec.t), 3, 19).sum(axis=2)
print(' t     mass  ph dec  score   md   K            F thumb idx mid   L(mm)          disp  ncont')
for i in np.flatnonzero((rec.t >= t0) & (rec.t <= t1))[::step]:
    print(f"{rec.t[i]:5.2f} {1000*rec.mass[i]:5.0f} {rec.phase[i]:2.0f} {rec.stability[i,3]:3.0f} {rec.stability[i,0]:7.1f} {rec.stability[i,1]:5.2f} "
          f"{np.array2string(rec.stiffness[i], precision=0, floatmode='fixed')}  {tac[i,0]:5.1f} {tac[i,1]:5.1f} {tac[i,2]:5.1f}  "
          f"{np.array2string(1000*rec.rest_length[i], precision=1)} {1000*rec.displacement[i]:5.1f} {rec.contacts[i]:.0f}")
print('drop', rec.drop_time, 'stop', rec.stop_time)
if hasattr(rec, 'samples') and len(rec.samples.get('t', [])):
    S = rec.samples; ts = np.asarray(S['t'])
    for i in np.flatnonzero((ts >= t0) & (ts <= t1))[::step]:
        g = S['gait_target'][i]; tips = S['tips'][i]
        f = int(g[0])
        d = np.linalg.norm(tips[f] - g[1:]) * 1000 if f >= 0 else float('nan')
        print(f"{ts[i]:5.2f} gait f={f} dist={d:5.1f}mm tips(mm) " + " ".join(np.array2string(1000*x, precision=1) for x in tips))
