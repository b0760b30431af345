#!/usr/bin/python3
"""Local gain of the shear term's stress feedback (docs/dem.md, Findings): for every sphere the
spectral radius of T_i(σ) = (1/V_i) Σ A|l| sym(n ⊗ (I − nnᵀ) σ n) on symmetric tensors (uniform
stress around the sphere), with Eq. 11's V and with the fabric normalisation.

Usage: /usr/bin/python3 reports/shear_gain.py RUN/dem.h5
"""
import h5py, numpy as np, sys
f = h5py.File(sys.argv[1])
x = f["spheres/position"][...]; R = f["spheres/radius"][...]; V = f["spheres/volume"][...]
P = f["bonds/pairs"][...]; A = f["bonds/area"][...]
d = x[P[:,1]] - x[P[:,0]]; L = np.linalg.norm(d, axis=1); n = d / L[:,None]
g = R[P[:,0]] + R[P[:,1]] - L
li = R[P[:,0]] - g/2; lj = R[P[:,1]] - g/2
N = len(x)
# basis of symmetric tensors (6) -> matrix of T_i per sphere: T(σ) = (1/V) Σ w sym(n ⊗ (I - n n^T) σ n)
def basis():
    B = []
    for (a,b) in [(0,0),(1,1),(2,2),(1,2),(0,2),(0,1)]:
        E = np.zeros((3,3)); E[a,b] = E[b,a] = 1.0 if a != b else 1.0
        if a != b: E /= np.sqrt(2)
        B.append(E)
    return B
B = basis()
T = np.zeros((N,6,6))
for k,E in enumerate(B):
    t = np.einsum('bij,bj->bi', np.broadcast_to(E,(len(n),3,3)), n)       # σ n
    t = t - np.sum(t*n,axis=1)[:,None]*n                                    # tangential
    S = 0.5*(n[:,:,None]*t[:,None,:] + t[:,:,None]*n[:,None,:])
    for side, w in ((0, A*li), (1, A*lj)):
        np.add.at(T[:,:,k], P[:,side], np.stack([np.sum(S*Bm,axis=(1,2)) for Bm in B],axis=1)*w[:,None])
T /= V[:,None,None]
ev = np.array([np.max(np.abs(np.linalg.eigvals(T[i]))) for i in range(N)])
print(f"{sys.argv[1]}: shear-feedback gain per sphere (uniform stress): median {np.median(ev):.3f}, 90% {np.percentile(ev,90):.3f}, max {ev.max():.3f}, share > 1: {np.mean(ev>1)*100:.1f} %")
# fabric-normalised: σ' = sym(N^-1 Σ w n ⊗ t)
Nf = np.zeros((N,3,3))
for side, w in ((0, A*li), (1, A*lj)):
    np.add.at(Nf, P[:,side], w[:,None,None]*n[:,:,None]*n[:,None,:])
Tf = np.zeros((N,6,6))
for k,E in enumerate(B):
    t = np.einsum('ij,bj->bi', E, n); t = t - np.sum(t*n,axis=1)[:,None]*n
    M = np.zeros((N,3,3))
    for side, w in ((0, A*li), (1, A*lj)):
        np.add.at(M, P[:,side], w[:,None,None]*n[:,:,None]*t[:,None,:])
    Q = np.linalg.pinv(Nf) @ M; Q = 0.5*(Q + Q.transpose(0,2,1))
    Tf[:,:,k] = np.stack([np.sum(Q*Bm,axis=(1,2)) for Bm in B],axis=1)
evf = np.array([np.max(np.abs(np.linalg.eigvals(Tf[i]))) for i in range(N)])
cond = np.linalg.cond(Nf)
print(f"  fabric-normalised: median {np.median(evf):.3f}, 90% {np.percentile(evf,90):.3f}, max {evf.max():.3f}, share > 1: {np.mean(evf>1)*100:.1f} %; fabric condition number median {np.median(cond):.1f} max {cond.max():.1f}")
