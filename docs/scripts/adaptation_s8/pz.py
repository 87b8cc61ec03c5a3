import numpy as np, sys
names = ['logK%d'%i for i in range(3)] + ['L%d'%i for i in range(3)] + ['T%d'%i for i in range(12)] + ['absdL%d'%i for i in range(3)] + ['dL1_%d'%i for i in range(3)] + ['dT%d'%i for i in range(12)]
for f in sys.argv[1:]:
    d = np.load(f'out/weight_s8/pipe_{f}.npz')
    z, sc, dec = d['z'], d['score'], d['decision']
    print(f, z.shape)
    h = slice(-100, None)
    zz, ss, dd = z[h], sc[h], dec[h]
    print(' hold unstable frac', np.mean(dd > 0), 'score min/median', ss.min().round(1), np.median(ss).round(1))
    un = dd > 0
    big = np.argsort(-np.abs(zz).mean(0))[:10]
    print(' largest mean|z|:', [(names[i], round(float(np.abs(zz[:, i]).mean()), 1)) for i in big])
    diff = zz[un].mean(0) - zz[~un].mean(0)
    top = np.argsort(-np.abs(diff))[:6]
    print(' unstable-vs-stable z diff:', [(names[i], round(float(diff[i]), 2)) for i in top])
    for k in range(0, 100, 4):
        i = len(z) - 100 + k
        print(f"   {k*0.02:4.2f} s={sc[i]:6.1f} d={dec[i]} " + ' '.join(f"{names[j]}={z[i,j]:5.1f}" for j in top[:6]))
