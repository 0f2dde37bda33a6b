"""Per training cell (100 trials, seed 0): the shielded shipped policy, ORCA with the robot sensor, the network alone
(RG/HP/LC/HO/TO). Usage: docs/ablations/safety-filter/cells_train.py DATA (needs target/release/rpl-train)."""
import json, subprocess, sys
scenes = ["hotel", "zara01", "zara02", "zara03", "students001", "students003"]
plans = {"shield": ["--planner","policy-orca"], "orca-robot": ["--planner","orca","--orca-sensing","robot"], "policy": ["--planner","policy"]}
for s in scenes:
    for mode in ("scn","solo"):
        for crowd in ("replay","reactive"):
            row=[]
            for name,args in plans.items():
                e=json.loads(subprocess.run(["target/release/rpl-train","eval","--data",sys.argv[1],"--scene",s,"--mode",mode,"--pedestrians",crowd,"--trials","100","--seed","0","--json"]+args,capture_output=True,text=True,check=True).stdout)
                row.append(f"{name} {e['rg']:.0f}/{e['hp']:.0f}/LC{e['lc']:.0f}/HO{e['ho']:.0f}/TO{e['timeout']:.0f}")
            print(s,mode,crowd," | ".join(row), flush=True)
