# Copyright 2026 rotor_crack_monitor developers
# SPDX-License-Identifier: Apache-2.0
"""
Newmark average-acceleration integration of the rotor with a breathing crack.

    M q'' + D q' + (K0 - E dK8(t) E') q = F(t),   D = Dd + Omega(t) G

Scheme: Newmark with gamma = 1/2, beta = 1/4 (unconditionally stable, second order, no
numerical damping). With a0 = 4/dt^2, a1 = 2/dt, a2 = 4/dt and A = K0 + a0 M + a1 D:

    (A - E dK8(t_{n+1}) E') q_{n+1} = F_{n+1} + M (a0 q_n + a2 v_n + a_n) + D (a1 q_n + v_n)
    a_{n+1} = a0 (q_{n+1} - q_n) - a2 v_n - a_n,   v_{n+1} = v_n + dt/2 (a_n + a_{n+1})

The crack term is implicit (taken at t_{n+1}, no one-step lag). A is factorised once; the
rank <= 4 crack change on 8 DOFs enters by the Woodbury identity (written here on the 8 DOFs;
the kernels use the 4 columns E U of its range U, the same update to rounding)

    q_{n+1} = y + Z (I_8 - dK8 S)^-1 dK8 E' y,   A y = rhs,  Z = A^-1 E,  S = E' Z,

a small solve per step, exact for any dK8. dK8(t) = w0 KA + w1 KB + w2 KC with
(w0, w1, w2) = f(psi) (1, cos 2psi, sin 2psi) (`crack.CrackStiffness.rotation_terms`), so the
per-step products dK8 S are combinations of three precomputed 8 x 8 matrices.

Further angle-dependent element losses (the shaft asymmetry of `nuisances.py`, weights
(1, cos 2psi, sin 2psi), rank 4 on a fixed basis of 4 columns) are more blocks of the same
update, E = [E_crack, E_1 B_1, ...]: an m x m solve per step (m = 8 + 4 per asymmetric
element), still exact and implicit, in a second kernel (`_newmark_blocks_kernel`); the crack
alone keeps the one-block kernel.

Which DOFs: only the lateral DOFs are loaded (gravity, unbalance, AMB, crack) and the
axial/torsional DOFs are uncoupled from them in M, D, G and K, so those stay exactly zero;
the integrator works on the lateral subsystem (n = 4 per node, node-major [x, y, alpha,
beta]). In that order M, D, K0 and A are block tridiagonal in 4 x 4 node blocks (one element
couples two nodes; half bandwidth 7); A is factorised as block LU without pivoting (its
symmetric part K0 + a0 M + a1 Dd is positive definite) and the step runs in one compiled loop
(numba).

Speed: the solve is a block Thomas solve unrolled for 4 x 4 blocks, because each node then
waits for one 4 x 4 product where a banded row-by-row substitution waits for every row; a
dense product with a precomputed A^-1 is L2-bound and grows as n^2, so it is not used. The
crack's 8 x 8 terms have rank 4 (`low_rank_basis`): the Woodbury solve is 4 x 4 with 4 columns
of Z. Measurements: docs/results/README.md (simulate).

Varying speed (`core.rig.speed_profile`): A is factorised at a reference speed and the rest
of Omega(t) G goes to the right-hand side, predicted with an extrapolated velocity and
corrected once with the predicted step's (`NewmarkIntegrator`): a second solve and two sparse
products per step in the same two kernels (`_gyro_correction`, `_gyro_corrector`); second
order and as stable as the implicit trapezoid.

`DenseNewmark` is the same scheme written plainly (full matrices, dense re-solve of
A - E dK8 E' every step): the tests' independent reference and the benchmark's baseline.
"""

import numba  # pinned: without it the step loop runs ~400x slower, so fail loudly instead
import numpy as np


def consistent_acceleration(mass, damping, stiffness, q, v, force):
    """Return a (n,) from M a = F - D v - K q (K the stiffness at that instant) [SI]."""
    return np.linalg.solve(mass, force - damping @ v - stiffness @ q)


def half_bandwidth(*matrices) -> int:
    """Return the largest |i - j| over the nonzero entries of the (n, n) matrices."""
    hb = 0
    for mat in matrices:
        i, j = np.nonzero(mat)
        if i.size:
            hb = max(hb, int(np.max(np.abs(i - j))))
    return hb


def to_ell(*matrices):
    """
    Return a common sparse-row (ELLPACK) storage of matrices with the union of their patterns.

    Returns (cols (n, w) int64, [vals (n, w) per matrix]); unused slots point at the row's
    own index with value 0.
    """
    n = matrices[0].shape[0]
    mask = np.zeros((n, n), dtype=bool)
    for mat in matrices:
        mask |= mat != 0.0
    width = max(1, int(mask.sum(axis=1).max()))
    cols = np.tile(np.arange(n)[:, None], (1, width)).astype(np.int64)
    vals = [np.zeros((n, width)) for _ in matrices]
    for i in range(n):
        js = np.flatnonzero(mask[i])
        cols[i, :js.size] = js
        for val, mat in zip(vals, matrices):
            val[i, :js.size] = mat[i, js]
    return cols, vals


def _gyro_correction(r, v, gcols, gval, d0, d1, gvp, gstar):  # pragma: no cover
    """
    Add the speed-change remainder of the damping to the rhs r (the predictor).

    r_i -= d0 (G v_n)_i + d1 (G v*_{n+1})_i with the extrapolated v*_{n+1} = 2 v_n -
    v_{n-1}, i.e. G v*_{n+1} = 2 G v_n - gvp (gvp holds G v_{n-1} on entry, G v_n on exit;
    gstar gets G v*_{n+1} for `_gyro_corrector`); d0, d1 = Omega(t_n) - Omega_ref,
    Omega(t_{n+1}) - Omega_ref [rad/s]; gcols, gval (n, w) the ELL storage of G.
    """
    for i in range(v.shape[0]):
        s = 0.0
        for k in range(gcols.shape[1]):
            s += gval[i, k] * v[gcols[i, k]]
        gstar[i] = 2.0 * s - gvp[i]
        r[i] -= d0 * s + d1 * gstar[i]
        gvp[i] = s


_gyro_correction = numba.njit(cache=True, nogil=True, fastmath=True)(_gyro_correction)


def _gyro_corrector(r, r0, dq, v, gcols, gval, d1, a1, gstar):  # pragma: no cover
    """
    Set r = r0 + d1 G (v*_{n+1} - v_{n+1}): the rhs with the predicted step's velocity.

    v_{n+1} = a1 dq - v_n from the predictor's step dq; r0 the predictor's rhs, gstar its
    G v*_{n+1} (`_gyro_correction`). One such pass makes the remainder implicit to
    O((d1 a1 |A^-1 G|)^2) (about 1e-6 of it at 5 Hz from Omega_ref, dt = 1e-4 s).
    """
    for i in range(r0.shape[0]):   # the padded length of `block_lu`'s blocks
        r[i] = r0[i]
    for i in range(v.shape[0]):
        s = 0.0
        for k in range(gcols.shape[1]):
            j = gcols[i, k]
            s += gval[i, k] * (a1 * dq[j] - v[j])
        r[i] += d1 * (gstar[i] - s)


_gyro_corrector = numba.njit(cache=True, nogil=True, fastmath=True)(_gyro_corrector)


def is_block_tridiagonal(mat, block) -> bool:
    """Return True if every nonzero of mat (n, n) is in a block row next to its block column."""
    i, j = np.nonzero(mat)
    return bool(np.all(np.abs(i // block - j // block) <= 1))


def block_lu(mat, hb, block=None):
    """
    Block LU factors of a block-tridiagonal matrix without pivoting (a block Thomas solve).

    Blocks of b rows: by default 4 when the matrix is block tridiagonal in blocks of 4 (the
    rotor's 4 lateral DOFs per node, nodes coupled to their neighbours only: half bandwidth 7),
    else b = hb (any band); the last block is padded with the identity. A = L U with L unit
    lower block bidiagonal (blocks L_i below the diagonal) and U upper block bidiagonal
    (diagonal S_i, the Schur complements, above it A_{i,i+1}). Returns (lower, inverse,
    right), each (n_blocks, b, b): L_i (lower[0] = 0), S_i^-1 and W_i = S_i^-1 A_{i,i+1}
    (right[-1] = 0), for `_block_solve`.
    """
    a = np.asarray(mat, dtype=float)
    n = a.shape[0]
    if block is None:
        block = 4 if is_block_tridiagonal(a, 4) else max(1, hb)
    b = int(block)
    if b < 1 or not is_block_tridiagonal(a, b):
        raise ValueError(f'the matrix is not block tridiagonal in blocks of {b}')
    nblk = -(-n // b)
    pad = np.eye(nblk * b)
    pad[:n, :n] = a
    lower, inverse, right = (np.zeros((nblk, b, b)) for _ in range(3))
    for i in range(nblk):
        o = i * b
        s = pad[o:o + b, o:o + b]
        if i > 0:
            lower[i] = pad[o:o + b, o - b:o] @ inverse[i - 1]
            s = s - lower[i] @ pad[o - b:o, o:o + b]
        inverse[i] = np.linalg.inv(s)
        if i + 1 < nblk:
            right[i] = inverse[i] @ pad[o:o + b, o + b:o + 2 * b]
    return lower, inverse, right


def low_rank_basis(terms, rtol=1e-12):
    """
    Return an orthonormal basis (k, r) of the column and row spaces of the (k, k) terms.

    r counts the singular values of [K_1, K_1', K_2, K_2', ...] above rtol times the largest,
    so basis basis' K basis basis' = K to rounding for every term (0 columns for zero terms).
    """
    stack = np.hstack([x for k in terms for x in (k, k.T)])
    u, sv, _vt = np.linalg.svd(stack)
    r = int(np.sum(sv > rtol * sv[0])) if sv.size and sv[0] > 0.0 else 0
    return np.ascontiguousarray(u[:, :r])


def _block_solve4(r, lower, inverse, right, y):  # pragma: no cover
    """
    Run `_block_solve` for b = 4, unrolled, the neighbour block's 4 values kept in registers.

    With a loop over b the compiled code keeps reloading the last block from memory and
    chains its sums; unrolled, a block costs one 4 x 4 product's latency (measured:
    docs/results/README.md, simulate).
    """
    nblk = lower.shape[0]
    p0 = r[0]
    p1 = r[1]
    p2 = r[2]
    p3 = r[3]
    for blk in range(nblk):
        o = 4 * blk
        if blk > 0:
            lo = lower[blk]
            t0 = r[o] - (lo[0, 0] * p0 + lo[0, 1] * p1 + lo[0, 2] * p2 + lo[0, 3] * p3)
            t1 = r[o + 1] - (lo[1, 0] * p0 + lo[1, 1] * p1 + lo[1, 2] * p2 + lo[1, 3] * p3)
            t2 = r[o + 2] - (lo[2, 0] * p0 + lo[2, 1] * p1 + lo[2, 2] * p2 + lo[2, 3] * p3)
            t3 = r[o + 3] - (lo[3, 0] * p0 + lo[3, 1] * p1 + lo[3, 2] * p2 + lo[3, 3] * p3)
            p0 = t0
            p1 = t1
            p2 = t2
            p3 = t3
        iv = inverse[blk]
        y[o] = iv[0, 0] * p0 + iv[0, 1] * p1 + iv[0, 2] * p2 + iv[0, 3] * p3
        y[o + 1] = iv[1, 0] * p0 + iv[1, 1] * p1 + iv[1, 2] * p2 + iv[1, 3] * p3
        y[o + 2] = iv[2, 0] * p0 + iv[2, 1] * p1 + iv[2, 2] * p2 + iv[2, 3] * p3
        y[o + 3] = iv[3, 0] * p0 + iv[3, 1] * p1 + iv[3, 2] * p2 + iv[3, 3] * p3
    o = 4 * (nblk - 1)
    p0 = y[o]
    p1 = y[o + 1]
    p2 = y[o + 2]
    p3 = y[o + 3]
    for blk in range(nblk - 2, -1, -1):
        o = 4 * blk
        w = right[blk]
        t0 = y[o] - (w[0, 0] * p0 + w[0, 1] * p1 + w[0, 2] * p2 + w[0, 3] * p3)
        t1 = y[o + 1] - (w[1, 0] * p0 + w[1, 1] * p1 + w[1, 2] * p2 + w[1, 3] * p3)
        t2 = y[o + 2] - (w[2, 0] * p0 + w[2, 1] * p1 + w[2, 2] * p2 + w[2, 3] * p3)
        t3 = y[o + 3] - (w[3, 0] * p0 + w[3, 1] * p1 + w[3, 2] * p2 + w[3, 3] * p3)
        y[o] = t0
        y[o + 1] = t1
        y[o + 2] = t2
        y[o + 3] = t3
        p0 = t0
        p1 = t1
        p2 = t2
        p3 = t3


_block_solve4 = numba.njit(cache=True, nogil=True, fastmath=True)(_block_solve4)


def _block_solve(r, lower, inverse, right, y):  # pragma: no cover
    """
    Solve A y = r with the factors of `block_lu` (r, y (n_blocks b,); r is overwritten).

    Forward y_i = r_i - L_i y_{i-1} (in r) with S_i^-1 y_i into y as it goes, then back
    y_i -= W_i y_{i+1}: each block waits for one b x b product of its neighbour instead of
    each row for the previous row (the banded substitution's latency chain). b = 4 (one
    node's lateral DOFs: the packaged rotors) runs `_block_solve4`.
    """
    nblk = lower.shape[0]
    b = lower.shape[1]
    if b == 4:
        _block_solve4(r, lower, inverse, right, y)
        return
    for blk in range(nblk):
        o = blk * b
        if blk > 0:
            for i in range(b):
                s = r[o + i]
                for j in range(b):
                    s -= lower[blk, i, j] * r[o - b + j]
                r[o + i] = s
        for i in range(b):
            s = 0.0
            for j in range(b):
                s += inverse[blk, i, j] * r[o + j]
            y[o + i] = s
    for blk in range(nblk - 2, -1, -1):
        o = blk * b
        for i in range(b):
            s = y[o + i]
            for j in range(b):
                s -= right[blk, i, j] * y[o + b + j]
            y[o + i] = s


_block_solve = numba.njit(cache=True, nogil=True, fastmath=True)(_block_solve)


def _small_solve(mat, rhs, dinv):  # pragma: no cover
    """
    Solve mat x = rhs in place (m x m, Gaussian elimination with partial pivoting).

    mat and rhs are overwritten (x in rhs); dinv (m,) scratch for the pivots' reciprocals
    (one division per column instead of one per row and per back-substituted entry).
    """
    m = rhs.shape[0]
    for col in range(m):
        piv = col
        big = abs(mat[col, col])
        for i in range(col + 1, m):
            if abs(mat[i, col]) > big:
                big = abs(mat[i, col])
                piv = i
        if piv != col:
            for j in range(m):
                tmp = mat[col, j]
                mat[col, j] = mat[piv, j]
                mat[piv, j] = tmp
            tmp = rhs[col]
            rhs[col] = rhs[piv]
            rhs[piv] = tmp
        inv = 1.0 / mat[col, col]
        dinv[col] = inv
        for i in range(col + 1, m):
            fac = mat[i, col] * inv
            for j in range(col + 1, m):
                mat[i, j] -= fac * mat[col, j]
            rhs[i] -= fac * rhs[col]
    for i in range(m - 1, -1, -1):
        s = rhs[i]
        for j in range(i + 1, m):
            s -= mat[i, j] * rhs[j]
        rhs[i] = s * dinv[i]


_small_solve = numba.njit(cache=True, nogil=True, fastmath=True)(_small_solve)


def _newmark_kernel(q, v, cols, mval, kval, lower, inverse, right, z, c0, bas, ka, kb, kc, pa,
                    pb, pc, weights, gvec, pidx, ploads, gcols, gval, dspeed, gvp, a1, a2,
                    decim, oidx, out):  # pragma: no cover
    """
    Run weights.shape[0] - 1 steps on (q, v) in place; record q[oidx] every decim steps.

    One crack on the 8 consecutive DOFs c0.., its loss bas' (w0 KA + w1 KB + w2 KC) bas on the
    rows of bas (r, 8) (r = 0: healthy); (lower, inverse, right) the factors of `block_lu`.
    dspeed (n_steps + 1,) Omega(t_j) - Omega_ref [rad/s] turns on `_gyro_correction` (empty:
    constant speed).
    """
    n = q.shape[0]
    nnz = cols.shape[1]
    nsteps = weights.shape[0] - 1
    rk = z.shape[1]
    cracked = rk > 0
    varying = dspeed.shape[0] > 0
    npad = lower.shape[0] * lower.shape[1]
    r = np.zeros(npad)
    r0 = np.zeros(npad)
    y = np.zeros(npad)
    gstar = np.zeros(n)
    passes = 2 if varying else 1   # a varying speed: predictor, then one corrector
    mat = np.empty((rk, rk))
    rhsr = np.empty(rk)
    dinv = np.empty(rk)
    qc = np.empty(rk)
    tc = np.empty(rk)
    iout = 0
    for step in range(nsteps):
        if step % decim == 0:
            for p in range(oidx.shape[0]):
                out[iout, p] = q[oidx[p]]
            iout += 1
        # rhs of (A - dK_{n+1}) dq = F_n + F_{n+1} + a2 M v_n - 2 K0 q_n + (dK_n + dK_{n+1}) q_n
        for i in range(n):
            s = gvec[i]
            for k in range(nnz):
                j = cols[i, k]
                s += mval[i, k] * v[j] + kval[i, k] * q[j]
            r[i] = s
        for p in range(pidx.shape[0]):
            r[pidx[p]] += ploads[step, p] + ploads[step + 1, p]
        if varying:
            _gyro_correction(r, v, gcols, gval, dspeed[step], dspeed[step + 1], gvp,
                             gstar)
        w0 = weights[step + 1, 0]
        w1 = weights[step + 1, 1]
        w2 = weights[step + 1, 2]
        active = cracked and (w0 != 0.0 or w1 != 0.0 or w2 != 0.0)
        if cracked:
            u0 = w0 + weights[step, 0]
            u1 = w1 + weights[step, 1]
            u2 = w2 + weights[step, 2]
            for c in range(rk):
                s = 0.0
                for a in range(8):
                    s += bas[c, a] * q[c0 + a]
                qc[c] = s
            for c in range(rk):
                s = 0.0
                for c2 in range(rk):
                    s += (u0 * ka[c, c2] + u1 * kb[c, c2] + u2 * kc[c, c2]) * qc[c2]
                tc[c] = s
            for a in range(8):
                s = 0.0
                for c in range(rk):
                    s += bas[c, a] * tc[c]
                r[c0 + a] += s
        if varying:
            for i in range(npad):
                r0[i] = r[i]   # _block_solve overwrites r
        for it in range(passes):
            if it > 0:   # the corrector: the remainder with the predicted v_{n+1}
                _gyro_corrector(r, r0, y, v, gcols, gval, dspeed[step + 1], a1, gstar)
            _block_solve(r, lower, inverse, right, y)
            if active:
                # Woodbury: dq = y + Z (I - dK S)^-1 dK E' y, dK on the basis (r x r)
                for c in range(rk):
                    s = 0.0
                    for a in range(8):
                        s += bas[c, a] * y[c0 + a]
                    qc[c] = s
                for c in range(rk):
                    s = 0.0
                    for c2 in range(rk):
                        s += (w0 * ka[c, c2] + w1 * kb[c, c2] + w2 * kc[c, c2]) * qc[c2]
                        mat[c, c2] = -(w0 * pa[c, c2] + w1 * pb[c, c2] + w2 * pc[c, c2])
                    mat[c, c] += 1.0
                    rhsr[c] = s
                _small_solve(mat, rhsr, dinv)
                for i in range(n):
                    s = 0.0
                    for j in range(rk):
                        s += z[i, j] * rhsr[j]
                    y[i] += s
        for i in range(n):
            dq = y[i]
            q[i] += dq
            v[i] = a1 * dq - v[i]
    return iout


def _newmark_blocks_kernel(q, v, cols, mval, kval, lower, inverse, right, z, bidx, bas, bstart,
                           ident, ka, kb, kc, pa, pb, pc, weights, gvec, pidx, ploads, gcols,
                           gval, dspeed, gvp, a1, a2, decim, oidx, out):  # pragma: no cover
    """
    Run `_newmark_kernel` with several low-rank blocks (weights (n_steps + 1, b, 3)).

    Block b acts on the 8 DOFs bidx[b] through the basis columns bas[bstart[b]:bstart[b + 1]]
    (each (8,)): its loss is E_b (w0 KA + w1 KB + w2 KC) E_b', E_b[bidx[b, a], c] = bas[c, a];
    ident[b] marks an identity basis, whose products are skipped.
    """
    n = q.shape[0]
    nnz = cols.shape[1]
    nsteps = weights.shape[0] - 1
    m = bas.shape[0]
    nblocks = bstart.shape[0] - 1
    varying = dspeed.shape[0] > 0
    npad = lower.shape[0] * lower.shape[1]
    r = np.zeros(npad)
    r0 = np.zeros(npad)
    y = np.zeros(npad)
    gstar = np.zeros(n)
    passes = 2 if varying else 1   # a varying speed: predictor, then one corrector
    mat = np.empty((m, m))
    rhsm = np.empty(m)
    dinv = np.empty(m)
    qc = np.empty(m)
    tc = np.empty(m)
    iout = 0
    for step in range(nsteps):
        if step % decim == 0:
            for p in range(oidx.shape[0]):
                out[iout, p] = q[oidx[p]]
            iout += 1
        # rhs of (A - dK_{n+1}) dq = F_n + F_{n+1} + a2 M v_n - 2 K0 q_n + (dK_n + dK_{n+1}) q_n
        for i in range(n):
            s = gvec[i]
            for k in range(nnz):
                j = cols[i, k]
                s += mval[i, k] * v[j] + kval[i, k] * q[j]
            r[i] = s
        for p in range(pidx.shape[0]):
            r[pidx[p]] += ploads[step, p] + ploads[step + 1, p]
        if varying:
            _gyro_correction(r, v, gcols, gval, dspeed[step], dspeed[step + 1], gvp,
                             gstar)
        for b in range(nblocks):
            u0 = weights[step + 1, b, 0] + weights[step, b, 0]
            u1 = weights[step + 1, b, 1] + weights[step, b, 1]
            u2 = weights[step + 1, b, 2] + weights[step, b, 2]
            lo = bstart[b]
            hi = bstart[b + 1]
            if ident[b]:
                for c in range(lo, hi):
                    qc[c] = q[bidx[b, c - lo]]
            else:
                for c in range(lo, hi):
                    s = 0.0
                    for a in range(8):
                        s += bas[c, a] * q[bidx[b, a]]
                    qc[c] = s
            for c in range(lo, hi):
                s = 0.0
                for c2 in range(lo, hi):
                    s += (u0 * ka[c, c2] + u1 * kb[c, c2] + u2 * kc[c, c2]) * qc[c2]
                tc[c] = s
            if ident[b]:
                for c in range(lo, hi):
                    r[bidx[b, c - lo]] += tc[c]
            else:
                for a in range(8):
                    s = 0.0
                    for c in range(lo, hi):
                        s += bas[c, a] * tc[c]
                    r[bidx[b, a]] += s
        if varying:
            for i in range(npad):
                r0[i] = r[i]   # _block_solve overwrites r
        for it in range(passes):
            if it > 0:   # the corrector: the remainder with the predicted v_{n+1}
                _gyro_corrector(r, r0, y, v, gcols, gval, dspeed[step + 1], a1, gstar)
            _block_solve(r, lower, inverse, right, y)
            if m > 0:
                # Woodbury: dq = y + Z (I - dK S)^-1 dK E' y
                for b in range(nblocks):
                    w0 = weights[step + 1, b, 0]
                    w1 = weights[step + 1, b, 1]
                    w2 = weights[step + 1, b, 2]
                    lo = bstart[b]
                    hi = bstart[b + 1]
                    if ident[b]:
                        for c in range(lo, hi):
                            qc[c] = y[bidx[b, c - lo]]
                    else:
                        for c in range(lo, hi):
                            s = 0.0
                            for a in range(8):
                                s += bas[c, a] * y[bidx[b, a]]
                            qc[c] = s
                    for c in range(lo, hi):
                        s = 0.0
                        for c2 in range(lo, hi):
                            s += (w0 * ka[c, c2] + w1 * kb[c, c2] + w2 * kc[c, c2]) * qc[c2]
                        for j in range(m):
                            mat[c, j] = -(w0 * pa[c, j] + w1 * pb[c, j] + w2 * pc[c, j])
                        mat[c, c] += 1.0
                        rhsm[c] = s
                _small_solve(mat, rhsm, dinv)
                for i in range(n):
                    s = 0.0
                    for j in range(m):
                        s += z[i, j] * rhsm[j]
                    y[i] += s
        for i in range(n):
            dq = y[i]
            q[i] += dq
            v[i] = a1 * dq - v[i]
    return iout


_compiled_kernel = numba.njit(cache=True, nogil=True, fastmath=True)(_newmark_kernel)
_compiled_blocks_kernel = numba.njit(cache=True, nogil=True, fastmath=True)(
    _newmark_blocks_kernel)


class NewmarkIntegrator:
    """
    Newmark average-acceleration stepper of the lateral subsystem with implicit low-rank terms.

    Parameters
    ----------
    mass, damping, stiffness : (n, n) M, D = Dd + Omega G, K0 (intact) [SI], banded in the
        node-major lateral order
    step_s : dt [s]
    crack : core.rig.crack.CrackStiffness or None (healthy)
    compiled : use the numba kernel (False runs the same loop in Python, for debugging)
    blocks : further angle-dependent stiffness losses on 8 DOFs each (e.g.
        core.rig.nuisances.AsymmetryStiffness): objects with `lateral_index` (8,),
        `weights(angle)` (n, 3), `rotation_terms()` (KA, KB, KC), each (r, r), and optionally
        `basis` (8, r) (default the identity), the loss on the 8 DOFs being
        basis (w0 KA + w1 KB + w2 KC) basis'; `loss(phi)` (8, 8) for `stiffness_at`
    crack_varies : keep the crack slot even when its depth is 0 now (`set_crack` later)
    gyroscopic : (n, n) G [N s/m, ...] or None: the damping's speed derivative dD/dOmega,
        for a varying speed (`run(..., speed_offsets=...)`, `set_damping`)

    All blocks enter one Woodbury update with E = [E_1 B_1, ..., E_b B_b] (sum of the ranks r
    columns; blocks may share DOFs): an m x m solve per step, exact for any weights.

    Varying speed: A = K0 + a0 M + a1 D_ref is factorised at a reference speed Omega_ref
    (D_ref = `damping`); the rest of the trapezoidal damping term, -(Omega_n - Omega_ref) G
    v_n - (Omega_{n+1} - Omega_ref) G v_{n+1}, goes to the right-hand side: predicted with
    v_{n+1} extrapolated as 2 v_n - v_{n-1}, then solved once more with the v_{n+1} of that
    predicted step (the corrector). The predictor alone is second order but not stable: its
    phase error feeds the near-Nyquist modes (4.93 kHz of the paper rig's 5 kHz at dt = 1e-4
    s, velocities alternating in sign, where 2 v_n - v_{n-1} is -3 v_{n+1}), which grew at
    0.25 1/s per Hz of |Omega - Omega_ref| against the model's 2.2e-3 1/s decay; one
    corrector leaves the implicit trapezoid's spectrum (test_speed_profile). Cost: a second
    solve per step, only while the speed varies. The caller refactorises (`set_damping`)
    when |Omega - Omega_ref| grows past its tolerance.

    """

    def __init__(self, mass, damping, stiffness, step_s, crack=None, compiled=True, blocks=(),
                 crack_varies=False, gyroscopic=None):
        """Factorise the effective stiffness once and precompute the Woodbury terms."""
        if not step_s > 0.0:
            raise ValueError(f'integration step must be > 0 s, got {step_s!r}')
        self.mass = np.asarray(mass, dtype=float)
        self.damping = np.asarray(damping, dtype=float)
        self.stiffness = np.asarray(stiffness, dtype=float)
        self.step_s = float(step_s)
        dt = self.step_s
        self.a0, self.a1, self.a2 = 4.0 / dt**2, 2.0 / dt, 4.0 / dt
        n = self.mass.shape[0]
        self.gyroscopic = None if gyroscopic is None else np.asarray(gyroscopic, dtype=float)
        extra = () if self.gyroscopic is None else (self.gyroscopic,)
        self.hb = max(1, half_bandwidth(self.mass, self.damping, self.stiffness, *extra))
        self._cols, (self._mval, self._kval) = to_ell(self.a2 * self.mass,
                                                      -2.0 * self.stiffness)
        if self.gyroscopic is None:
            self._gcols, self._gval = np.zeros((n, 1), dtype=np.int64), np.zeros((n, 1))
        else:
            self._gcols, (self._gval,) = to_ell(self.gyroscopic)
        self._gv_prev = np.zeros(n)  # G v_{n-1} of the speed correction [N]
        self._has_history = False
        keep = crack is not None and (crack_varies or not crack.is_zero)
        self.crack = crack if keep else None
        self.blocks = ([self.crack] if keep else []) + [b for b in blocks if not b.is_zero]
        self._kernel = _compiled_kernel if compiled else _newmark_kernel
        self._blocks_kernel = _compiled_blocks_kernel if compiled else _newmark_blocks_kernel
        self._setup_blocks()

    def _setup_blocks(self):
        """
        Lay out the Woodbury columns of every block, then factorise (`_factorise`).

        A block without a basis (the crack: 8 x 8 terms of rank <= 4) gets the orthonormal
        basis of its terms' range (`low_rank_basis`) when that has fewer than 8 columns, so the
        per-step Woodbury solve is 4 x 4 instead of 8 x 8 and Z has 4 columns (the same update
        to rounding: U U' K U U' = K).
        """
        n = self.mass.shape[0]
        nb = len(self.blocks)
        bases, self._reduce = [], []
        for block in self.blocks:
            basis = getattr(block, 'basis', None)
            reduce = None
            if basis is None:
                basis = low_rank_basis(block.rotation_terms())
                if basis.shape[1] < 8:
                    reduce = basis
                else:
                    basis = np.eye(8)
            bases.append(np.asarray(basis, dtype=float))
            self._reduce.append(reduce)
        self._bidx = np.array([b.lateral_index for b in self.blocks],
                              dtype=np.int64).reshape(nb, 8)
        self._bas = np.ascontiguousarray(np.vstack([bb.T for bb in bases]) if nb
                                         else np.zeros((0, 8)))
        self._bstart = np.concatenate([[0], np.cumsum([bb.shape[1] for bb in bases])]
                                      ).astype(np.int64)
        m = int(self._bstart[-1])
        self._ident = np.array([bb.shape == (8, 8) and np.array_equal(bb, np.eye(8))
                                for bb in bases], dtype=np.bool_)
        self._single = nb == 1 and self.blocks[0] is self.crack
        if self._single and not np.array_equal(self._bidx[0], self._bidx[0, 0] + np.arange(8)):
            raise ValueError('crack DOFs must be 8 consecutive lateral indices')
        self._e = np.zeros((n, m))  # E: columns of every block's basis scattered to its DOFs
        for i in range(nb):
            lo, hi = self._bstart[i], self._bstart[i + 1]
            self._e[self._bidx[i], lo:hi] += bases[i]
        self._ka, self._kb, self._kc = (np.zeros((m, m)) for _ in range(3))
        self._pa, self._pb, self._pc = (np.zeros((m, m)) for _ in range(3))
        self._factorise()

    def _factorise(self):
        """Factorise A = K0 + a0 M + a1 D (block LU) and redo the Woodbury Z, S and products."""
        eff = self.stiffness + self.a0 * self.mass + self.a1 * self.damping
        self._lower, self._inverse, self._right = block_lu(eff, self.hb)
        n, m = self._e.shape
        self._z = np.ascontiguousarray(np.linalg.solve(eff, self._e)) if m else np.zeros((n, 0))
        self._s = self._e.T @ self._z
        for i, block in enumerate(self.blocks):
            self._set_block(i, block)

    def set_damping(self, damping) -> None:
        """
        Refactorise for a new reference damping D_ref (n, n) (e.g. Dd + Omega_ref G) [SI].

        Costs one banded LU and an (n, m) solve (a few ms); the state and the speed
        correction's history are kept. Its pattern must stay inside the half bandwidth.
        """
        damping = np.asarray(damping, dtype=float)
        if half_bandwidth(damping) > self.hb:
            raise ValueError('set_damping: the damping is wider than the factorised band')
        self.damping = damping
        self._factorise()

    def _set_block(self, i, block):
        """Write block i's rotation terms (on its basis) and their Woodbury products."""
        rows = slice(int(self._bstart[i]), int(self._bstart[i + 1]))
        reduce = self._reduce[i]
        for k_all, p_all, k in zip((self._ka, self._kb, self._kc),
                                   (self._pa, self._pb, self._pc), block.rotation_terms()):
            if reduce is not None:
                k = reduce.T @ k @ reduce
            k_all[rows, rows] = k
            p_all[rows] = k @ self._s[rows]

    def set_crack(self, crack) -> None:
        """Replace the crack (same element; e.g. a deeper crack) without refactorising."""
        if self.crack is None:
            raise ValueError('this integrator has no crack slot (build it with crack_varies)')
        if not np.array_equal(crack.lateral_index, self.crack.lateral_index):
            raise ValueError('set_crack: the crack must stay in the same element')
        self.crack = crack
        self.blocks[0] = crack
        reduce = self._reduce[0]
        if reduce is not None and all(
                np.allclose(reduce @ (reduce.T @ k @ reduce) @ reduce.T, k, rtol=0.0,
                            atol=1e-12 * max(1.0, np.abs(k).max()))
                for k in crack.rotation_terms()):
            self._set_block(0, crack)  # same range (a deeper crack): no refactorisation
        else:
            self._setup_blocks()  # e.g. from a zero crack: new basis, Z and S

    def block_weights(self, angle_rad) -> np.ndarray:
        """(n_steps, n_blocks, 3) weights of every block at shaft angles phi [rad]."""
        angle = np.atleast_1d(np.asarray(angle_rad, dtype=float))
        out = np.zeros((angle.size, len(self.blocks), 3))
        for i, block in enumerate(self.blocks):
            out[:, i] = block.weights(angle)
        return out

    def stiffness_at(self, angle_rad: float) -> np.ndarray:
        """K(phi) (n, n): intact stiffness minus every block's loss at shaft angle phi [rad]."""
        k = self.stiffness.copy()
        for block in self.blocks:
            idx = block.lateral_index
            k[np.ix_(idx, idx)] -= block.loss(angle_rad)
        return k

    def run(self, q, v, angles_rad, point_index, point_loads, constant_force, decimation,
            output_index, speed_offsets=None):
        """
        Advance the state (q, v) in place by n_steps = len(angles_rad) - 1 steps.

        Parameters
        ----------
        q, v : numpy.ndarray
            (n,) C-contiguous float64 displacement and velocity (updated in place).
        angles_rad : numpy.ndarray
            (n_steps + 1,) shaft angle phi at t_0 (now) .. t_{n_steps} [rad].
        point_index : numpy.ndarray
            (k,) DOF indices of time-varying point loads.
        point_loads : numpy.ndarray
            (n_steps + 1, k) those loads at t_0 .. t_{n_steps} [N].
        constant_force : numpy.ndarray
            (n,) constant load (gravity) [N].
        decimation : int
            Record q[output_index] before every `decimation`-th step (n_steps must be a
            multiple of it).
        output_index : numpy.ndarray
            (p,) DOF indices recorded.
        speed_offsets : numpy.ndarray or None
            (n_steps + 1,) Omega(t_j) - Omega_ref at t_0 .. t_{n_steps} [rad/s], the speed's
            departure from the factorised reference (needs `gyroscopic`); None: constant
            speed (the kernels' original loop).

        Returns (n_steps // decimation, p) displacements at t_0, t_decimation, ... [m].

        The acceleration is not carried: average-acceleration Newmark with a consistent
        acceleration is the trapezoidal rule on (q, v), written here in increments,
        (A - dK_{n+1}) dq = F_n + F_{n+1} + a2 M v_n - 2 K0 q_n + (dK_n + dK_{n+1}) q_n,
        v_{n+1} = a1 dq - v_n, which needs two sparse products (M v, K0 q) instead of the
        banded M and D products of the textbook form (same numbers to round-off; tested
        against `DenseNewmark`).

        """
        n_steps = int(np.shape(angles_rad)[0]) - 1
        decimation = int(decimation)
        if n_steps < 0 or n_steps % decimation:
            raise ValueError(f'{n_steps} steps is not a multiple of the decimation {decimation}')
        if np.shape(point_loads)[0] != n_steps + 1:
            raise ValueError('point_loads needs one row per angle (n_steps + 1)')
        for name, arr in (('q', q), ('v', v)):
            if arr.dtype != np.float64 or not arr.flags.c_contiguous:
                raise TypeError(f'{name} must be a C-contiguous float64 array')
        out = np.zeros((n_steps // decimation, len(output_index)))
        weights = np.ascontiguousarray(self.block_weights(angles_rad))
        if speed_offsets is None:
            dspeed = np.zeros(0)
        else:
            if self.gyroscopic is None:
                raise ValueError('speed_offsets need an integrator built with gyroscopic')
            dspeed = np.ascontiguousarray(speed_offsets, dtype=float)
            if dspeed.shape != (n_steps + 1,):
                raise ValueError(f'speed_offsets must be (n_steps + 1,) = ({n_steps + 1},), '
                                 f'got {dspeed.shape}')
            if not self._has_history:  # first step: v_{n-1} = v_n (once, O(dt^2) locally)
                self._gv_prev = self.gyroscopic @ v
                self._has_history = True
        tail = (np.ascontiguousarray(2.0 * np.asarray(constant_force, dtype=float)),
                np.ascontiguousarray(point_index, dtype=np.int64),
                np.ascontiguousarray(point_loads, dtype=float), self._gcols, self._gval,
                dspeed, self._gv_prev, self.a1, self.a2,
                decimation, np.ascontiguousarray(output_index, dtype=np.int64), out)
        if self._single or not self.blocks:  # one crack or none: the 8 x 8 kernel
            c0 = int(self._bidx[0, 0]) if self.blocks else 0
            self._kernel(q, v, self._cols, self._mval, self._kval, self._lower, self._inverse,
                         self._right, self._z, c0, self._bas, self._ka, self._kb, self._kc,
                         self._pa, self._pb, self._pc, np.ascontiguousarray(weights.reshape(-1, 3))
                         if self.blocks else np.zeros((weights.shape[0], 3)), *tail)
        else:
            self._blocks_kernel(q, v, self._cols, self._mval, self._kval, self._lower,
                                self._inverse, self._right, self._z, self._bidx, self._bas,
                                self._bstart, self._ident, self._ka, self._kb, self._kc,
                                self._pa, self._pb, self._pc, weights, *tail)
        return out


class DenseNewmark:
    """
    The same Newmark scheme with full matrices and a dense solve of A - E dK8 E' every step.

    Reference for the tests (works on any DOF set, e.g. the full 6-DOF-per-node model) and
    the benchmark's baseline. `lagged=True` takes the crack force from the previous step's
    displacement instead (explicit pseudo-force, as ROSS does): test-only, first order.

    Parameters
    ----------
    mass, damping, stiffness : (n, n) [SI]
    step_s : dt [s]
    stiffness_at : callable phi -> (n, n) K(phi), or None (constant stiffness)
    lagged : treat the crack change explicitly with a one-step lag

    """

    def __init__(self, mass, damping, stiffness, step_s, stiffness_at=None, lagged=False):
        """Store the matrices; the lagged variant factorises A once."""
        self.mass, self.damping, self.stiffness = mass, damping, stiffness
        self.step_s = step_s
        self.stiffness_at = stiffness_at or (lambda _phi: stiffness)
        self.lagged = lagged
        dt = step_s
        self.a0, self.a1, self.a2 = 4.0 / dt**2, 2.0 / dt, 4.0 / dt
        self._dyn = self.a0 * mass + self.a1 * damping

    def step(self, q, v, a, angle_next_rad, force_next, damping_next=None):
        """
        Return (q, v, a) one step later; force_next (n,) is F at the end of the step.

        damping_next (n, n): the damping D(t_{n+1}) of a varying speed, fully implicit (the
        equation of motion holds at t_{n+1} with it); default the constant `damping`.
        """
        damping = self.damping if damping_next is None else damping_next
        dyn = self._dyn if damping_next is None else self.a0 * self.mass + self.a1 * damping
        rhs = (force_next + self.mass @ (self.a0 * q + self.a2 * v + a)
               + damping @ (self.a1 * q + v))
        if self.lagged:
            # crack pseudo-force (K0 - K(phi_{n+1})) q_n from the previous displacement
            rhs = rhs + (self.stiffness - self.stiffness_at(angle_next_rad)) @ q
            q_new = np.linalg.solve(self.stiffness + dyn, rhs)
        else:
            q_new = np.linalg.solve(self.stiffness_at(angle_next_rad) + dyn, rhs)
        a_new = self.a0 * (q_new - q) - self.a2 * v - a
        v_new = v + 0.5 * self.step_s * (a + a_new)
        return q_new, v_new, a_new
