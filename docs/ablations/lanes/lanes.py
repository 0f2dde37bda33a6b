"""How often a walking person follows a lane someone else walked shortly before (issue 13: a prior about the
people the robot cannot see). For every third sample of a moving person (speed > 0.5 m/s) in an EWAP
obsmat.txt: is there a sample of another moving person, from LO to HI seconds earlier, within R m and heading
the same way (cosine of the velocities > 0.7)? A window far in the past is the base rate of a crowded place.

python3 docs/ablations/lanes/lanes.py ../shared/datasets/eth/seq_hotel/obsmat.txt 0.04
(the second argument: seconds per frame, 0.4/6 for ETH, 1/25 for Hotel; see ../shared/datasets/README.md)
"""
import sys
import numpy as np

d = np.loadtxt(sys.argv[1])
seconds_per_frame = float(eval(sys.argv[2]))
t = d[:, 0] * seconds_per_frame
ids = d[:, 1].astype(int)
x, y, vx, vy = d[:, 2], d[:, 4], d[:, 5], d[:, 7]
speed = np.hypot(vx, vy)
moving = speed > 0.5
R = 0.5


def rate(lo, hi):
    followed, n = 0, 0
    for k in np.where(moving)[0][::3]:
        m = (ids != ids[k]) & moving & (t <= t[k] - lo) & (t >= t[k] - hi)
        n += 1
        if m.any():
            near = np.hypot(x[m] - x[k], y[m] - y[k]) < R
            same_way = (vx[m] * vx[k] + vy[m] * vy[k]) / (speed[m] * speed[k]) > 0.7
            followed += (near & same_way).any()
    return followed / n, n


for lo, hi in [(2, 20), (2, 60), (200, 218), (400, 418)]:
    r, n = rate(lo, hi)
    print(f"window {lo}-{hi} s before: {100 * r:.1f}% of {n} samples within {R} m of a same-way path")
