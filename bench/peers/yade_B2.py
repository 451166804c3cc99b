# B2 bonded specimen for Yade: CohFrictMat cohesive bonds (normal and shear only), kn = 2 E R1 R2
# / (R1 + R2) with E = 1e9 Pa (1e6 N/m at R = 1 mm), ks = kn/4, strengths 10 N at R = 1 mm,
# mu = 0.5 after breakage, no damping; bonds between all pairs with d <= 1.005 (R1 + R2) at
# the first step (Yade's own detection); two box platens, the top one moving down at 0.25 m/s.
# usage: yade -n -j THREADS -x yade_B2.py DATA B2 NSTEPS
import sys, time, math
data, state, nsteps = sys.argv[1], sys.argv[2], int(sys.argv[3])
lines = open('%s/%s.xyzr' % (data, state)).read().split('\n')
b = [float(v) for v in lines[0].split()[2:8]]
zlo, zhi = b[4], b[5]
coh = O.materials.append(CohFrictMat(young=1e9, poisson=0.25, frictionAngle=math.atan(0.5), density=2500,
                                     isCohesive=True, normalCohesion=1e7, shearCohesion=1e7,
                                     momentRotationLaw=False, label='coh'))
wm = O.materials.append(CohFrictMat(young=1e9, poisson=0.25, frictionAngle=math.atan(0.5), density=2500,
                                    isCohesive=False, momentRotationLaw=False, label='wall'))
rows = [l.split() for l in lines[1:] if l.strip()]
ids = O.bodies.append([sphere((float(x), float(y), float(z)), float(r), material='coh') for x, y, z, r in rows])
N = len(ids)
cx, cy = 0.5 * (b[0] + b[1]), 0.5 * (b[2] + b[3])
hx, th = 0.6 * (b[1] - b[0]), 1e-3
bot = O.bodies.append(utils.box((cx, cy, zlo - th), (hx, hx, th), fixed=True, material='wall'))
top = O.bodies.append(utils.box((cx, cy, zhi + th), (hx, hx, th), fixed=True, material='wall'))
O.bodies[top].state.vel = (0, 0, -0.25)
O.engines = [
    ForceResetter(),
    InsertionSortCollider([Bo1_Sphere_Aabb(aabbEnlargeFactor=1.005, label='bo'), Bo1_Box_Aabb()], verletDist=5e-5),
    InteractionLoop([Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=1.005, label='ig'), Ig2_Box_Sphere_ScGeom6D()],
                    [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True, label='ip')],
                    [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]),
    NewtonIntegrator(damping=0.0, gravity=(0, 0, 0)),
]
O.dt = 2.5e-7
O.run(1, True)  # the bonds are made here, not timed
bo.aabbEnlargeFactor = -1
ig.interactionDetectionFactor = -1
def bonds():
    return sum(1 for i in O.interactions
               if i.isReal and i.id1 < N and i.id2 < N and not i.phys.cohesionBroken)
b0 = bonds()
t0 = time.time()
O.run(nsteps, True)
wall = time.time() - t0
print('RESULT wall=%.6f N=%d steps=%d bonds0=%d bonds1=%d' % (wall, N, nsteps, b0, bonds()))
