# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
3D elasticity reference for the added compliance of a straight-front crack (issue 24).

Not a runtime or CI dependency: needs ``requirements-crack3d.txt`` (gmsh, scikit-fem, pyamg)
and writes ``test/data/crack3d/crack3d_reference.json``, which ``test/test_crack3d.py`` reads.
This script does not import rotor_crack_monitor: the numbers are independent of our model.

Problem (dimensionless: R = 1, E = 1, nu = 0.3; compliances in 1 / (E R^3))
    A solid cylinder of radius R and length L (axis z, -L/2 <= z <= L/2) with a straight-front
    crack in the mid plane z = 0: the cut y > R - a, depth a from the surface along the
    diameter (mouth at y = +R), front the chord y = R - a. Crack faces of zero thickness,
    open, no contact. Pure bending by end tractions sigma_zz = M y / I (moment about x, the
    axis parallel to the front: the crack opens) or M x / I (about y, perpendicular to the
    front), which is the exact Saint-Venant load, so the uncracked compliance is L / (E I).

Zero-thickness crack by symmetry
    Geometry and both bending loads are symmetric about z = 0, so only z >= 0 is meshed: on
    z = 0 the ligament (y < R - a) carries the symmetry condition u_z = 0 and the crack face
    (y > R - a) is free. This is exactly the zero-thickness open cut (the two faces move
    mirror-wise; their opening is 2 u_z). The same mesh with u_z = 0 on the whole of z = 0
    is the tied (closed) crack, i.e. the uncracked cylinder: the added compliance is the
    difference of two solves on one mesh, so the geometric error of the mesh cancels.
    ``--full-check`` solves the whole cylinder with duplicated nodes on the crack face once,
    to show the two agree.

Measure
    Compliance C = 2 u.f / M^2 (u.f / M^2 is the work-conjugate end rotation of the half
    model per unit moment; the end face is free to warp). Rigid motion left by the symmetry
    plane (x, y translation and rotation about z) is removed by three point constraints with
    zero reaction (the load has no x, y component).

Discretisation
    gmsh (OpenCASCADE) linear tetrahedra, refined towards the crack front by a distance field
    h = min(h_far, h_front + g d), turned into isoparametric quadratic tetrahedra (scikit-fem
    MeshTet2 / ElementTetP2) with the mid-side nodes of the lateral surface on the cylinder.
    Levels halve h_front (and shrink h_far); the compliance converges like h_front^p (the
    crack-front singularity), extrapolated by Richardson from the last three levels.

Run (from the repository root)::

    OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 nice -n 10 python
        scripts/crack3d/crack3d_reference.py [--quick] [--deep] [--contact] [--full-check]
"""

import argparse
import json
import math
import pathlib
import platform
import sys
import time

import gmsh
import numpy as np
import pyamg
import scipy
import scipy.sparse.linalg as spla
import skfem
from skfem.helpers import ddot, sym_grad, trace

try:  # the fastest solver here; pyamg (or SuperLU for small systems) without it
    import pypardiso
except ImportError:  # pragma: no cover - optional
    pypardiso = None

ROOT = pathlib.Path(__file__).resolve().parents[2]
OUT_FILE = ROOT / 'test' / 'data' / 'crack3d' / 'crack3d_reference.json'
RADIUS = 1.0
YOUNG = 1.0
NU = 0.3
A_OVER_D = [0.1, 0.2, 0.3, 0.4, 0.5]
L_OVER_D = [0.3, 1.0, 3.0]
# Mesh levels: (h_front / R, grading g, h_far / R). h_front halves per level and g shrinks
# with it (with a fixed g the error of the graded zone, ~ g^4, would not go to zero).
LEVELS = [(0.08, 0.40, 0.30), (0.04, 0.30, 0.25), (0.02, 0.22, 0.20)]
DEEP_LEVEL = (0.01, 0.16, 0.16)  # one case only (--deep): checks the extrapolation
QUICK_LEVELS = LEVELS[:2]
CONTACT_ANGLES_DEG = [90.0, 135.0]


def log(msg):
    """Print a progress line at once."""
    print(msg, flush=True)


def second_moment():
    """Return I = pi R^4 / 4 of the intact circle [R^4]."""
    return 0.25 * math.pi * RADIUS**4


# ---------------------------------------------------------------- mesh


def gmsh_mesh(a, half_length, level, full=False, sections=()):
    """
    Mesh the cylinder (z >= 0 half, or the whole with ``full``) with linear tetrahedra.

    Returns the points (3, N), the tetrahedra (4, T) and the mesh parameters. The plane
    z = 0 is split into the crack face (y > R - a) and the ligament; ``sections`` are extra
    planes z = const the mesh conforms to (for section rotations inside the segment).
    """
    h_front, grade, h_far = level
    gmsh.initialize(['-nopopup'])
    try:
        gmsh.option.setNumber('General.Terminal', 0)
        gmsh.option.setNumber('General.NumThreads', 1)
        gmsh.model.add('crack')
        occ = gmsh.model.occ
        z0 = -half_length if full else 0.0
        length = 2 * half_length if full else half_length
        vols = [(3, occ.addCylinder(0, 0, z0, 0, 0, length, RADIUS))]
        tools = []
        cuts = sorted(set([0.0] if full else []) | {float(s) for s in sections})
        for zc in cuts:
            tools.append((2, occ.addRectangle(-2 * RADIUS, -2 * RADIUS, zc, 4 * RADIUS,
                                              4 * RADIUS)))
        if a > 0.0:
            tools.append((2, occ.addRectangle(-2 * RADIUS, RADIUS - a, 0.0, 4 * RADIUS,
                                              RADIUS + a)))
        if tools:
            occ.fragment(vols, tools)
        occ.synchronize()
        # drop the parts of the cutting rectangles outside the cylinder
        bound = set()
        for dim, tag in gmsh.model.getEntities(3):
            bound |= {abs(t) for _, t in gmsh.model.getBoundary([(dim, tag)], oriented=False)}
        orphans = [(2, t) for _, t in gmsh.model.getEntities(2) if t not in bound]
        if orphans:
            occ.remove(orphans, recursive=True)
            occ.synchronize()
        fields = gmsh.model.mesh.field
        if a > 0.0:
            front = []
            for _, tag in gmsh.model.getEntities(1):
                x0, y0, zz0, x1, y1, zz1 = gmsh.model.getBoundingBox(1, tag)
                if (abs(zz0) < 1e-5 and abs(zz1) < 1e-5 and abs(y0 - (RADIUS - a)) < 1e-5
                        and abs(y1 - (RADIUS - a)) < 1e-5):
                    front.append(tag)
            if not front:
                raise RuntimeError('crack front curve not found')
            dist = fields.add('Distance')
            fields.setNumbers(dist, 'CurvesList', front)
            fields.setNumber(dist, 'Sampling', 400)
            size = fields.add('MathEval')
            fields.setString(size, 'F', f'min({h_far}, {h_front} + {grade} * F{dist})')
        else:
            size = fields.add('MathEval')
            fields.setString(size, 'F', f'{h_far}')
        fields.setAsBackgroundMesh(size)
        gmsh.option.setNumber('Mesh.MeshSizeExtendFromBoundary', 0)
        gmsh.option.setNumber('Mesh.MeshSizeFromPoints', 0)
        gmsh.option.setNumber('Mesh.MeshSizeFromCurvature', 0)
        gmsh.option.setNumber('Mesh.Algorithm', 6)
        gmsh.option.setNumber('Mesh.Algorithm3D', 1)
        gmsh.option.setNumber('Mesh.Optimize', 1)
        gmsh.model.mesh.generate(3)
        tags, coords, _ = gmsh.model.mesh.getNodes()
        _, elem_nodes = gmsh.model.mesh.getElementsByType(4)
        index = np.zeros(int(tags.max()) + 1, dtype=np.int64)
        index[tags.astype(np.int64)] = np.arange(len(tags))
        points = coords.reshape(-1, 3).T.copy()
        tets = index[elem_nodes.astype(np.int64)].reshape(-1, 4).T.copy()
    finally:
        gmsh.finalize()
    used = np.unique(tets)
    renum = -np.ones(points.shape[1], dtype=np.int64)
    renum[used] = np.arange(len(used))
    return points[:, used], renum[tets]


def split_crack_nodes(points, tets, a):
    """
    Duplicate the nodes on the crack face for the tetrahedra on the z > 0 side (full model).

    The front line (y = R - a) and the ligament stay shared: a cut of zero thickness.
    """
    on_face = (np.abs(points[2]) < 1e-9) & (points[1] > RADIUS - a + 1e-9)
    face_nodes = np.nonzero(on_face)[0]
    new_index = -np.ones(points.shape[1], dtype=np.int64)
    new_index[face_nodes] = points.shape[1] + np.arange(len(face_nodes))
    upper = points[2][tets].mean(axis=0) > 0.0
    t = tets.copy()
    sub = t[:, upper]
    hit = on_face[sub]
    sub[hit] = new_index[sub[hit]]
    t[:, upper] = sub
    return np.hstack([points, points[:, face_nodes]]), t


def quadratic_mesh(points, tets, a=None):
    """
    Return the isoparametric MeshTet2 with the lateral mid-side nodes on the cylinder.

    With the crack depth ``a``, the mid-side nodes of the edges that leave the crack front
    (y = R - a, z = 0) move to the quarter point (Barsoum's quarter-point element: the
    displacement along those edges gets the sqrt(r) of the crack-front field).
    """
    lin = skfem.MeshTet1(points, tets)
    quad = skfem.MeshTet2.from_mesh(lin)
    doflocs = quad.doflocs.copy()
    nv = lin.p.shape[1]
    mids = doflocs[:, nv:nv + lin.edges.shape[1]]
    if not np.allclose(mids, lin.p[:, lin.edges].mean(axis=1)):  # pragma: no cover
        raise RuntimeError('unexpected P2 dof order: edge dofs do not follow the vertices')
    if a is not None and a > 0.0:
        on_front = (np.abs(lin.p[2]) < 1e-9) & (np.abs(lin.p[1] - (RADIUS - a)) < 1e-9)
        ef = on_front[lin.edges]
        for tip, other in ((0, 1), (1, 0)):
            sel = ef[tip] & ~ef[other]
            e = np.nonzero(sel)[0]
            vt = lin.p[:, lin.edges[tip, e]]
            vo = lin.p[:, lin.edges[other, e]]
            doflocs[:, nv + e] = vt + 0.25 * (vo - vt)
    bfac = lin.boundary_facets()
    fp = lin.p[:, lin.facets[:, bfac]]  # (3, 3 vertices, nf)
    r = np.hypot(fp[0], fp[1])
    normal = np.cross(fp[:, 1] - fp[:, 0], fp[:, 2] - fp[:, 0], axis=0)
    normal /= np.linalg.norm(normal, axis=0)
    lateral = bfac[np.all(np.abs(r - RADIUS) < 1e-6, axis=0) & (np.abs(normal[2]) < 0.7)]
    dofs = quad.dofs.get_facet_dofs(lateral).flatten()
    rr = np.hypot(doflocs[0, dofs], doflocs[1, dofs])
    doflocs[0, dofs] *= RADIUS / rr
    doflocs[1, dofs] *= RADIUS / rr
    return skfem.MeshTet2(doflocs, quad.t)


# ---------------------------------------------------------------- solve


def _lame():
    return (YOUNG * NU / ((1 + NU) * (1 - 2 * NU)), YOUNG / (2 * (1 + NU)))


@skfem.BilinearForm
def _elasticity(u, v, w):
    lam, mu = _lame()
    eps_u, eps_v = sym_grad(u), sym_grad(v)
    return 2 * mu * ddot(eps_u, eps_v) + lam * trace(eps_u) * trace(eps_v)


@skfem.LinearForm
def _bend_x(v, w):
    # sigma_zz = M y / I on the end face, outward normal +z (M = 1)
    return w.x[1] / second_moment() * v[2] * w.n[2]


@skfem.LinearForm
def _bend_y(v, w):
    return w.x[0] / second_moment() * v[2] * w.n[2]


@skfem.LinearForm
def _section_x(v, w):
    return w.x[1] / second_moment() * v[2]


@skfem.LinearForm
def _section_y(v, w):
    return w.x[0] / second_moment() * v[2]


def _rigid_modes(basis):
    """Return the 6 rigid-body modes (N, 6) of a vector P2 basis (near null space for AMG)."""
    x = basis.doflocs
    n = basis.N
    modes = np.zeros((n, 6))
    dof_comp = np.zeros(n, dtype=int)
    for k, name in enumerate(('u^1', 'u^2', 'u^3')):
        dof_comp[basis.get_dofs().all(name)] = k
    for k in range(3):
        modes[dof_comp == k, k] = 1.0
    px, py, pz = x
    c = dof_comp
    # rotations about x, y, z: (0, -z, y), (z, 0, -x), (-y, x, 0)
    modes[c == 1, 3] = -pz[c == 1]
    modes[c == 2, 3] = py[c == 2]
    modes[c == 0, 4] = pz[c == 0]
    modes[c == 2, 4] = -px[c == 2]
    modes[c == 0, 5] = -py[c == 0]
    modes[c == 1, 5] = px[c == 1]
    return modes


def _solve(k, rhs, fixed, modes, tol=1e-11):
    """Solve K u = f with u[fixed] = 0: direct for small systems, else AMG-preconditioned CG."""
    n = k.shape[0]
    free = np.setdiff1d(np.arange(n), fixed)
    kf = k[free][:, free].tocsr()
    out = np.zeros((n, rhs.shape[1]))
    info = {'free_dofs': int(len(free))}
    t0 = time.perf_counter()
    if pypardiso is not None:
        solver = pypardiso.PyPardisoSolver()
        x = solver.solve(kf, np.ascontiguousarray(rhs[free]))
        solver.free_memory(everything=True)
        out[free] = x
        info['solver'] = 'pardiso (mkl)'
    elif len(free) <= 12000:
        lu = spla.splu(kf.tocsc(), permc_spec='MMD_AT_PLUS_A')
        out[free] = lu.solve(rhs[free])
        info['solver'] = 'superlu'
    else:
        ml = pyamg.smoothed_aggregation_solver(kf, B=modes[free], symmetry='hermitian',
                                               strength=('symmetric', {'theta': 0.0}),
                                               smooth='energy', max_coarse=2000)
        info['solver'] = 'pyamg_sa_cg'
        info['iterations'] = []
        for j in range(rhs.shape[1]):
            res = []
            x = ml.solve(rhs[free, j], tol=tol, accel='cg', maxiter=600, residuals=res)
            out[free, j] = x
            info['iterations'].append(len(res) - 1)
            rel = np.linalg.norm(rhs[free, j] - kf @ x) / np.linalg.norm(rhs[free, j])
            if rel > 1e-8:
                raise RuntimeError(f'CG did not converge: relative residual {rel:.2e}')
    res = np.linalg.norm(rhs[free] - kf @ out[free], axis=0) / np.linalg.norm(rhs[free], axis=0)
    info['relative_residual'] = float(res.max())
    info['solve_s'] = time.perf_counter() - t0
    return out, info


def _nearest(points, target, mask):
    idx = np.nonzero(mask)[0]
    d = np.linalg.norm(points[:, idx] - np.asarray(target)[:, None], axis=0)
    return idx[np.argmin(d)]


def solve_segment(a, half_length, level, sections=(), quarter_point=True):
    """
    Solve the half model of one segment: the open crack and the tied (closed) crack.

    Returns a dict of compliances [1/(E R^3)] for the full length L = 2 half_length, about x
    (the front-parallel axis) and y, and the mesh size.
    """
    t0 = time.perf_counter()
    points, tets = gmsh_mesh(a, half_length, level, sections=sections)
    t_mesh = time.perf_counter() - t0
    mesh = quadratic_mesh(points, tets, a if quarter_point else None)
    basis = skfem.Basis(mesh, skfem.ElementVector(skfem.ElementTetP2()), intorder=4)
    t1 = time.perf_counter()
    k = skfem.asm(_elasticity, basis)
    end = mesh.facets_satisfying(lambda x: np.abs(x[2] - half_length) < 1e-9,
                                 boundaries_only=True)
    fb = skfem.FacetBasis(mesh, basis.elem, facets=end, intorder=4)
    f = np.column_stack([skfem.asm(_bend_x, fb), skfem.asm(_bend_y, fb)])
    t_asm = time.perf_counter() - t1
    plane = mesh.facets_satisfying(lambda x: np.abs(x[2]) < 1e-9, boundaries_only=True)
    mid = mesh.p[:, mesh.facets[:, plane]].mean(axis=1)
    ligament = plane[mid[1] < RADIUS - a]
    crack_face = plane[mid[1] >= RADIUS - a]
    dofs_lig = basis.get_dofs(ligament).all('u^3')
    dofs_all = basis.get_dofs(plane).all('u^3')
    p = mesh.p[:, :basis.nodal_dofs.shape[1]]  # vertices (MeshTet2.p holds all P2 nodes)
    on_lig = (np.abs(p[2]) < 1e-9) & (p[1] < RADIUS - a - 1e-6)
    n0 = _nearest(p, (0.0, -0.5 * RADIUS, 0.0), on_lig)
    n1 = _nearest(p, (-0.5 * RADIUS, -0.5 * RADIUS, 0.0), on_lig)
    nd = basis.nodal_dofs
    pins = np.array([nd[0, n0], nd[1, n0], nd[1, n1]])
    modes = _rigid_modes(basis)
    i_fe = float(skfem.asm(skfem.Functional(lambda w: w.x[1]**2), fb))
    out = {'nodes_p1': int(points.shape[1]), 'tetrahedra': int(tets.shape[1]),
           'dofs': int(basis.N), 'crack_face_facets': int(len(crack_face)),
           'end_face_i_fe_over_exact': i_fe / second_moment(),
           'mesh_s': t_mesh, 'assembly_s': t_asm}
    sec = {}
    for name, fixed in (('open', np.union1d(dofs_lig, pins)),
                        ('tied', np.union1d(dofs_all, pins))):
        if name == 'open' and a == 0.0:
            continue
        u, info = _solve(k, f, fixed, modes)
        c = 2.0 * np.einsum('ij,ij->j', u, f)
        out[name] = {'compliance_x_e_r3': float(c[0]), 'compliance_y_e_r3': float(c[1]),
                     'solve': info}
        for zs in sections:
            sf = mesh.facets_satisfying(lambda x, zs=zs: np.abs(x[2] - zs) < 1e-9)
            sb = skfem.FacetBasis(mesh, basis.elem, facets=sf, intorder=4)
            g = np.column_stack([skfem.asm(_section_x, sb), skfem.asm(_section_y, sb)])
            rot = 2.0 * np.einsum('ij,ij->j', u, g)
            sec.setdefault(f'{zs:g}', {})[name] = {'rotation_x_e_r3': float(rot[0]),
                                                   'rotation_y_e_r3': float(rot[1])}
    if sec:
        out['sections_half_z_over_r'] = sec
    out['total_s'] = time.perf_counter() - t0
    return out


def solve_contact(a, half_length, level, psi_deg):
    """
    Solve the half model with unilateral contact on the crack face (the breathing crack).

    The bending stress is sigma_zz = (M / I) (-cos psi y + sin psi x): psi = 180 deg puts the
    mouth (y = +R) in tension (fully open), psi = 0 in compression (closed), psi = 90 deg
    bends about y (half open). Contact: u_z >= 0 on the crack face (the mirror face moves by
    -u_z), solved by a primal-dual active set on the face's u_z DOFs. Returns the rotations
    about x and y per unit moment [1/(E R^3)] and the closed fraction of the face DOFs.
    """
    psi = math.radians(psi_deg)
    points, tets = gmsh_mesh(a, half_length, level)
    mesh = quadratic_mesh(points, tets, a)
    basis = skfem.Basis(mesh, skfem.ElementVector(skfem.ElementTetP2()), intorder=4)
    k = skfem.asm(_elasticity, basis).tocsr()
    end = mesh.facets_satisfying(lambda x: np.abs(x[2] - half_length) < 1e-9,
                                 boundaries_only=True)
    fb = skfem.FacetBasis(mesh, basis.elem, facets=end, intorder=4)
    fx, fy = skfem.asm(_bend_x, fb), skfem.asm(_bend_y, fb)
    f = -math.cos(psi) * fx + math.sin(psi) * fy
    plane = mesh.facets_satisfying(lambda x: np.abs(x[2]) < 1e-9, boundaries_only=True)
    mid = mesh.p[:, mesh.facets[:, plane]].mean(axis=1)
    dofs_lig = basis.get_dofs(plane[mid[1] < RADIUS - a]).all('u^3')
    face = np.setdiff1d(basis.get_dofs(plane[mid[1] >= RADIUS - a]).all('u^3'), dofs_lig)
    p = mesh.p[:, :basis.nodal_dofs.shape[1]]
    on_lig = (np.abs(p[2]) < 1e-9) & (p[1] < RADIUS - a - 1e-6)
    n0 = _nearest(p, (0.0, -0.5 * RADIUS, 0.0), on_lig)
    n1 = _nearest(p, (-0.5 * RADIUS, -0.5 * RADIUS, 0.0), on_lig)
    nd = basis.nodal_dofs
    base = np.union1d(dofs_lig, np.array([nd[0, n0], nd[1, n0], nd[1, n1]]))
    modes = _rigid_modes(basis)
    active = np.zeros(0, dtype=np.int64)
    history = []
    for it in range(40):
        u, _ = _solve(k, f[:, None], np.union1d(base, active), modes)
        u = u[:, 0]
        react = (k @ u - f)[face]  # force the mirror face exerts; > 0 pushes the face up
        closed = np.isin(face, active)
        scale = max(np.abs(react).max(), 1e-30)
        new_closed = np.where(closed, react > -1e-9 * scale, u[face] < 0.0)
        history.append(int(new_closed.sum()))
        if np.array_equal(new_closed, closed):
            break
        active = face[new_closed]
    rot_x, rot_y = 2.0 * u @ fx, 2.0 * u @ fy
    return {'psi_deg': psi_deg, 'dofs': int(basis.N), 'iterations': it + 1,
            'closed_fraction_of_face_dofs': float(np.mean(np.isin(face, active))),
            'active_set_history': history,
            'rotation_x_e_r3': float(rot_x), 'rotation_y_e_r3': float(rot_y),
            'compliance_along_load_e_r3': float(2.0 * u @ f)}


def solve_full_model(a, half_length, level):
    """
    Solve the whole cylinder with duplicated crack-face nodes (no symmetry), open crack.

    Rigid motion is removed by six point constraints: the loads are self-equilibrated (up to
    quadrature), projected onto the range of K first.
    """
    points, tets = gmsh_mesh(a, half_length, level, full=True)
    points, tets = split_crack_nodes(points, tets, a)
    mesh = quadratic_mesh(points, tets, a)
    basis = skfem.Basis(mesh, skfem.ElementVector(skfem.ElementTetP2()), intorder=4)
    k = skfem.asm(_elasticity, basis)
    f = np.zeros((basis.N, 2))
    for zend in (half_length, -half_length):
        fac = mesh.facets_satisfying(lambda x, ze=zend: np.abs(x[2] - ze) < 1e-9,
                                     boundaries_only=True)
        fb = skfem.FacetBasis(mesh, basis.elem, facets=fac, intorder=4)
        f += np.column_stack([skfem.asm(_bend_x, fb), skfem.asm(_bend_y, fb)])
    modes = _rigid_modes(basis)
    q, _ = np.linalg.qr(modes)
    f -= q @ (q.T @ f)
    p = mesh.p[:, :basis.nodal_dofs.shape[1]]
    nd = basis.nodal_dofs
    n0 = _nearest(p, (0.0, -0.5, -half_length), np.abs(p[2] + half_length) < 1e-9)
    n1 = _nearest(p, (0.0, 0.5, -half_length), np.abs(p[2] + half_length) < 1e-9)
    n2 = _nearest(p, (0.5, -0.5, -half_length), np.abs(p[2] + half_length) < 1e-9)
    pins = np.array([nd[0, n0], nd[1, n0], nd[2, n0], nd[0, n1], nd[2, n1], nd[2, n2]])
    u, info = _solve(k, f, pins, modes)
    c = np.einsum('ij,ij->j', u, f)
    return {'dofs': int(basis.N), 'compliance_x_e_r3': float(c[0]),
            'compliance_y_e_r3': float(c[1]), 'solve': info}


# ---------------------------------------------------------------- driver


def richardson(h, c):
    """
    Extrapolate c(h) -> h = 0 from the last three levels (h halving), c = c0 + k h^p.

    Returns (c0, p, error estimate |c_last - c0|); p is clipped to [0.5, 4].
    """
    c1, c2, c3 = c[-3:]
    d1, d2 = c1 - c2, c2 - c3
    ratio = h[-3] / h[-2]
    if d1 * d2 <= 0.0 or abs(d2) < 1e-15:
        return c3, float('nan'), abs(d2)
    p = math.log(abs(d1 / d2)) / math.log(ratio)
    p = min(max(p, 0.5), 4.0)
    c0 = c3 - d2 / (ratio**p - 1.0)
    return c0, p, abs(c3 - c0)


def main():
    """Run the 3D reference and write the JSON."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[1])
    parser.add_argument('--quick', action='store_true',
                        help='two coarse levels, a/D 0.2 and 0.4, L/D 1 (a smoke check)')
    parser.add_argument('--out', type=pathlib.Path, default=None)
    parser.add_argument('--levels', type=int, default=len(LEVELS))
    parser.add_argument('--extras-only', action='store_true',
                        help='only --deep / --contact / --full-check, added to the existing --out')
    parser.add_argument('--depths', type=float, nargs='+', default=None, help='a/D values')
    parser.add_argument('--lengths', type=float, nargs='+', default=None, help='L/D values')
    parser.add_argument('--full-check', action='store_true',
                        help='also solve the whole cylinder with duplicated crack-face nodes')
    parser.add_argument('--deep', action='store_true',
                        help='a fourth, finer level for a/D 0.4, L/D 1 (checks extrapolation)')
    parser.add_argument('--contact', action='store_true',
                        help='breathing: unilateral contact at intermediate angles, a/D 0.4')
    args = parser.parse_args()
    levels = QUICK_LEVELS if args.quick else LEVELS[:args.levels]
    depths = args.depths or ([0.2, 0.4] if args.quick else A_OVER_D)
    lengths = args.lengths or ([1.0] if args.quick else L_OVER_D)
    out_file = args.out or (OUT_FILE.with_name('crack3d_quick.json') if args.quick
                            else OUT_FILE)
    t_start = time.perf_counter()
    i0 = second_moment()
    result = {
        'description': 'Added bending compliance of a straight-front open crack in a solid '
                       'cylinder, 3D linear elasticity (scripts/crack3d/crack3d_reference.py)',
        'units': 'R = 1, E = 1: compliance in 1/(E R^3) [rad/(N m) times E R^3]; cbar = '
                 'compliance E R^3 / (1 - nu^2), comparable to the Papadopoulos c55',
        'axes': 'x parallel to the crack front (bending about x opens the crack), y '
                'perpendicular; crack mouth at y = +R, depth a along -y',
        'poisson_ratio': NU,
        'model': 'half model z >= 0 (symmetry), P2 isoparametric tetrahedra, end tractions '
                 'sigma_zz = M y / I (or M x / I), compliance = 2 u.f / M^2',
        'levels': [{'h_front_over_r': lv[0], 'grading': lv[1], 'h_far_over_r': lv[2]}
                   for lv in levels],
        'versions': {'python': platform.python_version(), 'gmsh': gmsh.__version__,
                     'scikit_fem': skfem.__version__, 'numpy': np.__version__,
                     'scipy': scipy.__version__, 'pyamg': pyamg.__version__},
        'closed_form': [], 'cases': []}
    if args.extras_only:
        result = json.loads(out_file.read_text())
        lengths = []
    # 1. closed form: the uncracked cylinder, L / (E I), on a crack-free mesh
    for l_d in lengths:
        half = l_d * RADIUS
        exact = 2 * half / (YOUNG * i0)
        r = solve_segment(0.0, half, levels[min(1, len(levels) - 1)])
        cx, cy = r['tied']['compliance_x_e_r3'], r['tied']['compliance_y_e_r3']
        entry = {'l_over_d': l_d, 'exact_l_over_ei_e_r3': exact, 'fe_x_e_r3': cx,
                 'fe_y_e_r3': cy, 'rel_error_x': cx / exact - 1, 'rel_error_y': cy / exact - 1,
                 'dofs': r['dofs']}
        result['closed_form'].append(entry)
        log(f'closed form L/D={l_d}: L/(EI)={exact:.6f} FE x {cx:.6f} '
            f'({entry["rel_error_x"]:+.2e}) y {cy:.6f} ({entry["rel_error_y"]:+.2e}) '
            f'{r["dofs"]} dofs {r["total_s"]:.1f} s')
    # 2. cracked segments
    for l_d in lengths:
        half = l_d * RADIUS
        exact = 2 * half / (YOUNG * i0)
        sections = [s_d * 2 * RADIUS for s_d in (0.15, 0.5, 1.5) if s_d < 0.5 * l_d]
        sections = sections if l_d >= 3.0 else []
        for a_d in depths:
            a = a_d * 2 * RADIUS
            case = {'a_over_d': a_d, 'l_over_d': l_d, 'uncracked_exact_e_r3': exact,
                    'levels': []}
            for lv in levels:
                r = solve_segment(a, half, lv, sections=sections)
                ox, oy = r['open']['compliance_x_e_r3'], r['open']['compliance_y_e_r3']
                tx, ty = r['tied']['compliance_x_e_r3'], r['tied']['compliance_y_e_r3']
                r['added_x_e_r3'] = ox - tx
                r['added_y_e_r3'] = oy - ty
                r['tied_rel_error_x'] = tx / exact - 1
                r['h_front_over_r'] = lv[0]
                case['levels'].append(r)
                log(f'a/D={a_d} L/D={l_d} h={lv[0]}: dC_x={ox - tx:.6f} dC_y={oy - ty:.6f} '
                    f'tied err {tx / exact - 1:+.1e} dofs {r["dofs"]} '
                    f'{r["open"]["solve"]["solver"]} {r["total_s"]:.1f} s')
            hs = [lv['h_front_over_r'] for lv in case['levels']]
            for ax in ('x', 'y'):
                c = [lv[f'added_{ax}_e_r3'] for lv in case['levels']]
                if len(c) >= 3:
                    c0, p, err = richardson(hs, c)
                else:
                    c0, p, err = c[-1], float('nan'), abs(c[-1] - c[-2])
                case[f'added_{ax}_e_r3'] = c0
                case[f'added_{ax}_order'] = p
                case[f'added_{ax}_error_estimate_e_r3'] = err
                case[f'added_{ax}_finest_e_r3'] = c[-1]
                case[f'cbar_{ax}'] = c0 / (1 - NU**2)
            log(f'  -> a/D={a_d} L/D={l_d}: dC_x={case["added_x_e_r3"]:.6f} '
                f'(p={case["added_x_order"]:.2f}) dC_y={case["added_y_e_r3"]:.6f} '
                f'(p={case["added_y_order"]:.2f}) cbar_x={case["cbar_x"]:.5f}')
            result['cases'].append(case)
            out_file.parent.mkdir(parents=True, exist_ok=True)
            out_file.write_text(json.dumps(result, indent=1) + '\n')
    if args.deep:
        a_d, l_d = 0.4, 1.0
        r = solve_segment(a_d * 2 * RADIUS, l_d * RADIUS, DEEP_LEVEL)
        r['added_x_e_r3'] = r['open']['compliance_x_e_r3'] - r['tied']['compliance_x_e_r3']
        r['added_y_e_r3'] = r['open']['compliance_y_e_r3'] - r['tied']['compliance_y_e_r3']
        r.update(a_over_d=a_d, l_over_d=l_d, h_front_over_r=DEEP_LEVEL[0],
                 level={'h_front_over_r': DEEP_LEVEL[0], 'grading': DEEP_LEVEL[1],
                        'h_far_over_r': DEEP_LEVEL[2]})
        result['deep_level_check'] = r
        log(f'deep level a/D={a_d} L/D={l_d}: dC_x={r["added_x_e_r3"]:.6f} '
            f'dC_y={r["added_y_e_r3"]:.6f} dofs {r["dofs"]} {r["total_s"]:.0f} s')
    if args.contact:
        a_d, l_d = 0.4, 1.0
        result['contact'] = {'a_over_d': a_d, 'l_over_d': l_d, 'level': levels[-1],
                             'uncracked_exact_e_r3': 2 * l_d * RADIUS / (YOUNG * i0),
                             'angles': []}
        for psi in CONTACT_ANGLES_DEG:
            r = solve_contact(a_d * 2 * RADIUS, l_d * RADIUS, levels[-1], psi)
            result['contact']['angles'].append(r)
            log(f'contact psi={psi}: rot_x {r["rotation_x_e_r3"]:.6f} rot_y '
                f'{r["rotation_y_e_r3"]:.6f} closed {r["closed_fraction_of_face_dofs"]:.2f} '
                f'iterations {r["iterations"]}')
    if args.full_check:
        a_d, l_d = 0.4, 1.0
        r = solve_full_model(a_d * 2 * RADIUS, l_d * RADIUS, levels[1])
        half = solve_segment(a_d * 2 * RADIUS, l_d * RADIUS, levels[1])
        r['half_model_open_x_e_r3'] = half['open']['compliance_x_e_r3']
        r['half_model_open_y_e_r3'] = half['open']['compliance_y_e_r3']
        r['a_over_d'], r['l_over_d'] = a_d, l_d
        result['full_model_check'] = r
        log(f'full model a/D={a_d} L/D={l_d}: C_x {r["compliance_x_e_r3"]:.6f} vs half '
            f'{r["half_model_open_x_e_r3"]:.6f}; C_y {r["compliance_y_e_r3"]:.6f} vs '
            f'{r["half_model_open_y_e_r3"]:.6f}')
    result['wall_time_extras_s' if args.extras_only else 'wall_time_s'] = \
        time.perf_counter() - t_start
    out_file.parent.mkdir(parents=True, exist_ok=True)
    out_file.write_text(json.dumps(result, indent=1) + '\n')
    log(f'wrote {out_file} in {time.perf_counter() - t_start:.0f} s')
    return 0


if __name__ == '__main__':
    sys.exit(main())
