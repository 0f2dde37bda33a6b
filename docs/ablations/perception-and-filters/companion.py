"""The companion's position as the runtime has it, against the emulated world's truth: the UWB marker of /people
and the laser track nearest it (within 0.6 m), over recordings of `rpl-tools sim --mode scn --record`.
Usage: companion.py FILE.mcap... (env RPL_TOOLS as perception.py, whose helpers it uses)."""
import sys, math, os
src=open(os.path.join(os.path.dirname(os.path.abspath(__file__)), "perception.py")).read().split("LIST = ")[0]
g={}; exec(src,g)
eu=[];el=[];nol=0;n=0
for f in sys.argv[1:]:
    truth,people,pose=g['topic'](f,"/sim/truth"),g['topic'](f,"/people"),g['topic'](f,"/robot/pose")
    rows=[]
    for t in sorted(truth):
        if t not in pose: continue
        e=truth[t]["entities"][0]["cylinders"]
        comp=[g['xy'](c) for c in e if g['close'](c["color"],g['COMP'])]
        rob=[g['xy'](c) for c in e if not (g['close'](c["color"],g['PED']) or g['close'](c["color"],g['COMP']))][0]
        p=pose[t]['pose']['position']; rows.append((t,comp,rob,(p['x'],p['y'])))
    th,(tx,ty)=g['fit']([(r[3],r[2]) for r in rows]); ct,st=math.cos(th),math.sin(th)
    W=lambda x,y:(ct*x-st*y+tx,st*x+ct*y+ty)
    for t,comp,rob,_ in rows:
        if not comp: continue
        c=comp[0]; U=None; T=[]
        for en in people.get(t,{}).get("entities",[]):
            if en["id"]=="people":
                for cy in en["cylinders"]:
                    if g['close'](cy["color"],g['COMP']): U=W(*g['xy'](cy))
                    else: T.append(W(*g['xy'](cy)))
        if U is None: continue
        n+=1; eu.append(math.dist(U,c))
        near=[q for q in T if math.dist(q,U)<=0.6]
        if near:
            q=min(near,key=lambda q:math.dist(q,U)); el.append(math.dist(q,c))
        else: nol+=1
eu.sort(); el.sort()
q=lambda a,p:a[int(p*(len(a)-1))]
print(f"{n} periods: UWB error median {q(eu,.5):.3f} p90 {q(eu,.9):.3f} p99 {q(eu,.99):.3f}; laser track (within 0.6 m of UWB) in {len(el)} periods: median {q(el,.5):.3f} p90 {q(el,.9):.3f} p99 {q(el,.99):.3f}; none in {nol}")
