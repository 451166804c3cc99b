# B1 granular box for Yade: FrictMat with kn = 2 E R1 R2 / (R1 + R2), so E = 1e9 Pa gives
# kn = 1e6 N/m at R = 1 mm (kn varies by +-10 % with the radii), ks/kn = 0.25, mu = 0.5, no
# damping, no gravity; the spheres flagged frozen are fixed.
# usage: yade -n -j THREADS -x yade_B1.py DATA STATE NSTEPS
import sys, time, math
data, state, nsteps = sys.argv[1], sys.argv[2], int(sys.argv[3])
rows = [l.split() for l in open('%s/%s.xyzr' % (data, state)) if l.strip() and not l.startswith('#')]
O.materials.append(FrictMat(young=1e9, poisson=0.25, frictionAngle=math.atan(0.5), density=2500, label='m'))
ids = O.bodies.append([sphere((float(x), float(y), float(z)), float(r), material='m', fixed=(q == '1'))
                       for x, y, z, r, q in rows])
N = len(ids)
mobile = [i for i, row in zip(ids, rows) if row[4] == '0']
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb()], verletDist=5e-5),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom()], [Ip2_FrictMat_FrictMat_FrictPhys()],
                    [Law2_ScGeom_FrictPhys_CundallStrack()]),
    NewtonIntegrator(damping=0.0, gravity=(0, 0, 0)),
]
O.dt = 2.5e-7
O.run(1, True)  # the collider's first pass, not timed
def contacts():
    c = [0] * N
    for i in O.interactions:
        if i.isReal:
            c[i.id1] += 1
            c[i.id2] += 1
    return sum(c[i] for i in mobile) / len(mobile)
t0 = time.time()
O.run(nsteps, True)
wall = time.time() - t0
print('RESULT wall=%.6f N=%d steps=%d contacts=%.4f' % (wall, N, nsteps, contacts()))
