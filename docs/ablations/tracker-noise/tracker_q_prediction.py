import sys, numpy as np
d = np.loadtxt(sys.argv[1]); spf = float(eval(sys.argv[2])); noise = float(sys.argv[3]) if len(sys.argv)>3 else 0.02
rng = np.random.default_rng(0)
t = d[:,0]*spf; ids = d[:,1].astype(int)
R = 0.05**2; dt = 0.1
def kf(z, Q):
    n = len(z); out = np.zeros((n,2))
    p, v = z[0], 0.0; P = np.array([[R,0],[0,1.0]])
    for k in range(n):
        if k>0:
            p += v*dt
            P = np.array([[P[0,0]+dt*(P[0,1]+P[1,0])+dt*dt*P[1,1]+Q*dt**3/3, P[0,1]+dt*P[1,1]+Q*dt*dt/2],[P[1,0]+dt*P[1,1]+Q*dt*dt/2, P[1,1]+Q*dt]])
            s = P[0,0]+R; k0, k1 = P[0,0]/s, P[1,0]/s; y = z[k]-p; p += k0*y; v += k1*y
            P = np.array([[(1-k0)*P[0,0],(1-k0)*P[0,1]],[P[1,0]-k1*P[0,0], P[1,1]-k1*P[0,1]]])
        out[k] = (p, v)
    return out
tracks = []
for i in np.unique(ids):
    m = ids==i; tt = t[m]; 
    if len(tt) < 12: continue
    g = np.arange(tt[0], tt[-1], dt)
    xs = np.interp(g, tt, d[m,2]); ys = np.interp(g, tt, d[m,4])
    tracks.append((xs, ys))
for Q in [4.0, 2.0, 1.0, 0.5, 0.25, 0.1, 0.05]:
    errs = {10:[], 20:[], 28:[]}
    for xs, ys in tracks:
        zx = xs + rng.normal(0, noise, len(xs)); zy = ys + rng.normal(0, noise, len(ys))
        fx, fy = kf(zx, Q), kf(zy, Q)
        for k in range(15, len(xs)-28, 3):
            if np.hypot(xs[k]-xs[k-4], ys[k]-ys[k-4])/0.4 < 0.3: continue
            for h in errs:
                px = fx[k,0] + fx[k,1]*h*dt; py = fy[k,0] + fy[k,1]*h*dt
                errs[h].append(np.hypot(px-xs[k+h], py-ys[k+h]))
    print(f"Q {Q}: " + "  ".join(f"{h/10:.1f} s {np.mean(e):.3f} m, >0.5 m {100*np.mean(np.array(e)>0.5):.0f}%" for h, e in errs.items()), f"n={len(errs[10])}")
