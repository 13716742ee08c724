import sys
import numpy as np
from stylecomp.io.bvh import load_motion
from stylecomp.retarget.mapping import auto_map
from stylecomp.retarget.solve import retarget
from stylecomp.retarget.up import detect_up
M='/work/shared/mocap/'
b = load_motion(M+'bandai1_walk_normal_001.bvh'); c = load_motion(M+'cmu_131_02.bvh')
print(detect_up(b), detect_up(c))
for base, style in ((b, c), (c, b)):
    m = auto_map(base, style)
    print(m.table()); print(m.notes)
    r = retarget(style, base, m)
    print(r.scale, r.free, r.shared, r.errors, r.notes)
from stylecomp.core.kinematics import world_positions, point_parents
m = auto_map(b, c); r = retarget(c, b, m)
R = world_positions(r.motion, end_sites=True); S = world_positions(c, end_sites=True)
pairs = m.index_pairs(); par = point_parents(b.skeleton)
for p, sp in pairs.items():
    a = par[p]
    while a >= 0 and a not in pairs: a = par[a]
    if a < 0: continue
    u = R[:, p]-R[:, a]; v = S[:, sp]-S[:, pairs[a]]
    ang = np.degrees(np.arccos(np.clip((u*v).sum(-1)/np.linalg.norm(u,axis=-1)/np.linalg.norm(v,axis=-1), -1, 1)))
    print(m.base_names[a], '->', m.base_names[p], round(ang.mean(),2), round(ang.max(),2))
