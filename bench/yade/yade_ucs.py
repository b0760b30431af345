# Runs inside YADE (yade -n -x -j1 yade_ucs.py RUN_DIR RESULT.json LOAD_STEPS MAX_STEPS [DAMPING]):
# the same spheres and the same bonds as a demfem run (RUN_DIR/dem.h5), each bond a YADE
# cohesive-frictional contact (CohFrictMat, Law2_ScGeom6D_CohFrictPhys_CohesionMoment) whose
# normal and shear stiffness are set to demfem's k_n = A E / L and k_t = A G / L (Eqs. 15-16),
# with rotations blocked as in demfem's standard law; the platen layers get opposite z
# velocities (x, y free), then hold until the unbalanced force ratio is below 1e-4; local
# (non-viscous) damping DAMPING (default 0.7). Writes the step count, wall time and the platen force.
import json
import math
import sys
import time

import h5py
import numpy as np
from yade import O, utils
from yade.wrapper import (Bo1_Sphere_Aabb, CohFrictMat, ForceResetter, Ig2_Sphere_Sphere_ScGeom6D,
                          InsertionSortCollider, InteractionLoop,
                          Ip2_CohFrictMat_CohFrictMat_CohFrictPhys,
                          Law2_ScGeom6D_CohFrictPhys_CohesionMoment, NewtonIntegrator)
from yade import Vector3

run_dir, result_path = sys.argv[1], sys.argv[2]
load_steps, max_steps = int(sys.argv[3]), int(sys.argv[4])
summary = json.load(open(run_dir + "/summary.json"))
scene = summary["demfem"]["scene"]
E, nu, rho = scene["material"]["E"], scene["material"]["nu"], scene["material"]["density"]
strain = scene["load"]["strain"]
G = E / (2 * (1 + nu))
with h5py.File(run_dir + "/dem.h5") as f:
    x = f["spheres/position"][...]
    r = f["spheres/radius"][...]
    platen = f["spheres/platen"][...]
    pairs = f["bonds/pairs"][...]
    area = f["bonds/area"][...]
    length = f["bonds/initial_length"][...]
    box = f.attrs["box"]

mat = O.materials.append(CohFrictMat(young=E, poisson=G / E, density=rho, frictionAngle=0.5,
                                     normalCohesion=1e30, shearCohesion=1e30, isCohesive=True,
                                     momentRotationLaw=False))
for xi, ri in zip(x, r):
    O.bodies.append(utils.sphere(Vector3(*xi), float(ri), material=mat))
bo1 = Bo1_Sphere_Aabb(aabbEnlargeFactor=1.001)
# YADE scales the relative velocity at the contact by (R1 + R2) / distance unless told not to;
# demfem's tangential spring sees the plain relative displacement of the centres
ig2 = Ig2_Sphere_Sphere_ScGeom6D(interactionDetectionFactor=1.001, avoidGranularRatcheting=False)
newton = NewtonIntegrator(damping=float(sys.argv[5]) if len(sys.argv) > 5 else 0.7, gravity=(0, 0, 0))
O.engines = [
    ForceResetter(),
    InsertionSortCollider([bo1]),
    InteractionLoop([ig2], [Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=True,
                                                                     setCohesionOnNewContacts=False)],
                    [Law2_ScGeom6D_CohFrictPhys_CohesionMoment()]),
    newton,
]
O.dt = summary["dem"]["time_step"]
travel = 0.5 * strain * box[2]
speed = travel / (load_steps * O.dt)
for b in O.bodies:
    b.state.blockedDOFs = "xyzXYZ"  # nothing moves while the bonds are made
O.step()  # creates the bonds at the rest state
bo1.aabbEnlargeFactor = 1.0
ig2.interactionDetectionFactor = 1.0

stiffness = {}
for (i, j), a, l in zip(pairs, area, length):
    stiffness[(int(i), int(j))] = (a * E / l, a * G / l)
matched = 0
real = [inter for inter in O.interactions if inter.isReal]
for inter in real:
    key = (min(inter.id1, inter.id2), max(inter.id1, inter.id2))
    if key in stiffness:
        inter.phys.kn, inter.phys.ks = stiffness.pop(key)
        # demfem bonds are stress-free at rest (method notes section 2); the lattice's nearest
        # neighbours overlap, so the rest penetration is the bond's unloaded state
        inter.phys.unp = inter.geom.penetrationDepth
        matched += 1
extra = len(real) - matched
if stiffness or extra:
    raise SystemExit(f"yade_ucs: {len(stiffness)} demfem bonds have no YADE contact and {extra} "
                     "YADE contacts have no demfem bond")
for b, p in zip(O.bodies, platen):
    b.state.blockedDOFs = "zXYZ" if p != 0 else "XYZ"
    b.state.vel = Vector3(0, 0, 0)
O.step()
rest_force = max(inter.phys.normalForce.norm() for inter in real)

top = [b.id for b, p in zip(O.bodies, platen) if p > 0]
bottom = [b.id for b, p in zip(O.bodies, platen) if p < 0]
for i in top:
    O.bodies[i].state.vel = Vector3(0, 0, -speed)
for i in bottom:
    O.bodies[i].state.vel = Vector3(0, 0, speed)

start = time.time()
O.run(load_steps, True)
for i in top + bottom:
    O.bodies[i].state.vel = Vector3(0, 0, 0)
platen_ids = set(top + bottom)


def unbalanced():
    """demfem's measure: the mean out-of-balance force of the free degrees of freedom (the
    platens' z reaction is a load, not an imbalance) over the mean bond normal force.
    (utils.unbalancedForce() counts the platen reactions.)"""
    residual = 0.0
    for b in O.bodies:
        f = O.forces.f(b.id)
        residual += math.hypot(f[0], f[1]) if b.id in platen_ids else f.norm()
    contact = sum(abs(i.phys.normalForce.norm()) for i in real)
    return (residual / len(O.bodies)) / (contact / len(real))


steps = load_steps
while steps < max_steps:
    O.run(200, True)
    steps += 200
    if unbalanced() < 1e-4:
        break
wall = time.time() - start
force_top = sum(O.forces.f(i)[2] for i in top)  # the specimen pushes the top layer up
force_bottom = -sum(O.forces.f(i)[2] for i in bottom)
moved = O.bodies[top[0]].state.pos[2] - x[top[0]][2] - (O.bodies[bottom[0]].state.pos[2] - x[bottom[0]][2])
eps = -moved / box[2]
E_macro = 0.5 * (force_top + force_bottom) / (box[0] * box[1]) / eps
# per-bond forces in demfem's order and sign (normal: compression positive; tangential: on i).
# YADE's laws apply -(normalForce + shearForce) to id1 and +(...) to id2, with geom.normal from
# id1 to id2 and normalForce = k_n u_n normal (u_n > 0 in compression).
index = {(int(i), int(j)): k for k, (i, j) in enumerate(pairs)}
normal = np.zeros(len(pairs))
tangential = np.zeros((len(pairs), 3))
for inter in real:
    k = index[(min(inter.id1, inter.id2), max(inter.id1, inter.id2))]
    on_i = -1.0 if inter.id1 < inter.id2 else 1.0  # i = the smaller id
    normal[k] = inter.phys.normalForce.dot(inter.geom.normal)
    tangential[k] = [on_i * c for c in inter.phys.shearForce]
np.savez(result_path + ".forces.npz", normal=normal, tangential=tangential,
         position=np.array([list(b.state.pos) for b in O.bodies]))
json.dump({"steps": steps, "wall_seconds": wall, "bonds": matched,
           "bond_steps_per_second": steps * matched / wall, "E_macro": E_macro, "strain": eps,
           "unbalanced": unbalanced(), "rest_force": rest_force,
           "reaction": 0.5 * (force_top + force_bottom),
           "yade_threads": O.numThreads}, open(result_path, "w"), indent=1)
print(f"yade: {steps} steps, {matched} bonds, {wall:.2f} s, E_macro {E_macro:.6g} Pa")
