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
rank <= 4 crack change on 8 DOFs enters by the Woodbury identity

    q_{n+1} = y + Z (I_8 - dK8 S)^-1 dK8 E' y,   A y = rhs,  Z = A^-1 E,  S = E' Z,

an 8 x 8 solve per step, exact for any dK8. dK8(t) = w0 KA + w1 KB + w2 KC with
(w0, w1, w2) = f(psi) (1, cos 2psi, sin 2psi) (`crack.CrackStiffness.rotation_terms`), so the
per-step products dK8 S are combinations of three precomputed 8 x 8 matrices.

Further angle-dependent element losses (the shaft asymmetry of `nuisances.py`, weights
(1, cos 2psi, sin 2psi), rank 4 on a fixed basis of 4 columns) are more blocks of the same
update, E = [E_crack, E_1 B_1, ...]: an m x m solve per step (m = 8 + 4 per asymmetric
element), still exact and implicit, in a second kernel (`_newmark_blocks_kernel`); the crack
alone keeps the 8 x 8 kernel, so the ideal rig is unchanged bit for bit.

Which DOFs: only the lateral DOFs are loaded (gravity, unbalance, AMB, crack) and the
axial/torsional DOFs are uncoupled from them in M, D, G and K, so those stay exactly zero;
the integrator works on the lateral subsystem (n = 4 per node, node-major [x, y, alpha,
beta]). In that order M, D, K0 and A are banded (half bandwidth 7: one element couples two
nodes); A is factorised as banded LU without pivoting (its symmetric part K0 + a0 M + a1 Dd is
positive definite, so no pivoting is needed) and the step runs in one compiled loop (numba).

Varying speed (`core.rig.speed_profile`): A is factorised at a reference speed and the rest
of Omega(t) G goes to the right-hand side with an extrapolated velocity (`NewmarkIntegrator`),
a sparse product per step in the same two kernels (`_gyro_correction`); still second order.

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


def band_lu(mat, hb):
    """
    LU factors of a banded matrix without pivoting, in band storage.

    Returns (lower (n, hb), upper (n, hb + 1), inverse diagonal (n,)) with
    lower[i, k] = L[i, i - hb + k] (unit diagonal not stored) and upper[i, k] = U[i, i + k].
    """
    a = np.array(mat, dtype=float)
    n = a.shape[0]
    for p in range(n - 1):
        stop = min(n, p + hb + 1)
        if a[p, p] == 0.0:
            raise np.linalg.LinAlgError('zero pivot in banded LU')
        a[p + 1:stop, p] /= a[p, p]
        a[p + 1:stop, p + 1:stop] -= np.outer(a[p + 1:stop, p], a[p, p + 1:stop])
    lower = np.zeros((n, hb))
    upper = np.zeros((n, hb + 1))
    for k in range(1, hb + 1):
        i = np.arange(k, n)
        lower[i, hb - k] = a[i, i - k]
    for k in range(0, hb + 1):
        i = np.arange(0, n - k)
        upper[i, k] = a[i, i + k]
    return lower, upper, 1.0 / upper[:, 0]


def _gyro_correction(r, hb, v, gcols, gval, d0, d1, gvp):  # pragma: no cover
    """
    Add the speed-change remainder of the damping to the padded rhs r and keep G v_n in gvp.

    r[hb + i] -= d0 (G v_n)_i + d1 (G v*_{n+1})_i with the extrapolated v*_{n+1} = 2 v_n -
    v_{n-1}, i.e. G v*_{n+1} = 2 G v_n - gvp (gvp holds G v_{n-1} on entry, G v_n on exit);
    d0, d1 = Omega(t_n) - Omega_ref, Omega(t_{n+1}) - Omega_ref [rad/s]; gcols, gval (n, w)
    the ELL storage of G.
    """
    for i in range(v.shape[0]):
        s = 0.0
        for k in range(gcols.shape[1]):
            s += gval[i, k] * v[gcols[i, k]]
        r[hb + i] -= (d0 + 2.0 * d1) * s - d1 * gvp[i]
        gvp[i] = s


_gyro_correction = numba.njit(cache=True, nogil=True, fastmath=True)(_gyro_correction)


def _newmark_kernel(q, v, cols, mval, kval, lb, ub, uinv, z, c0, ka, kb, kc, pa, pb, pc,
                    weights, gvec, pidx, ploads, gcols, gval, dspeed, gvp, a1, a2, decim, oidx,
                    out):  # pragma: no cover
    """
    Run weights.shape[0] - 1 steps on (q, v) in place; record q[oidx] every decim steps.

    dspeed (n_steps + 1,) Omega(t_j) - Omega_ref [rad/s] turns on `_gyro_correction` (empty:
    constant speed, the loop of before the speed profiles, bit for bit).
    """
    n = q.shape[0]
    hb = lb.shape[1]
    nnz = cols.shape[1]
    nsteps = weights.shape[0] - 1
    cracked = z.shape[1] == 8
    varying = dspeed.shape[0] > 0
    r = np.zeros(n + 2 * hb)  # padded: r[hb + i] is row i
    mat = np.empty((8, 8))
    rhs8 = np.empty(8)
    qc = np.empty(8)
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
            r[hb + i] = s
        for p in range(pidx.shape[0]):
            r[hb + pidx[p]] += ploads[step, p] + ploads[step + 1, p]
        if varying:
            _gyro_correction(r, hb, v, gcols, gval, dspeed[step], dspeed[step + 1], gvp)
        w0 = weights[step + 1, 0]
        w1 = weights[step + 1, 1]
        w2 = weights[step + 1, 2]
        active = cracked and (w0 != 0.0 or w1 != 0.0 or w2 != 0.0)
        if cracked:
            u0 = w0 + weights[step, 0]
            u1 = w1 + weights[step, 1]
            u2 = w2 + weights[step, 2]
            for j in range(8):
                qc[j] = q[c0 + j]
            for i in range(8):
                s = 0.0
                for j in range(8):
                    s += (u0 * ka[i, j] + u1 * kb[i, j] + u2 * kc[i, j]) * qc[j]
                r[hb + c0 + i] += s
        # banded LU solve A y = rhs (unit lower, then upper), in the padded vector
        for i in range(n):
            s = r[hb + i]
            for k in range(hb):
                s -= lb[i, k] * r[i + k]
            r[hb + i] = s
        for i in range(n - 1, -1, -1):
            s = r[hb + i]
            for k in range(1, hb + 1):
                s -= ub[i, k] * r[hb + i + k]
            r[hb + i] = s * uinv[i]
        if active:
            # Woodbury: dq = y + Z (I - dK S)^-1 dK E' y
            for i in range(8):
                s = 0.0
                for j in range(8):
                    s += (w0 * ka[i, j] + w1 * kb[i, j] + w2 * kc[i, j]) * r[hb + c0 + j]
                    mat[i, j] = -(w0 * pa[i, j] + w1 * pb[i, j] + w2 * pc[i, j])
                mat[i, i] += 1.0
                rhs8[i] = s
            for col in range(8):  # Gaussian elimination, partial pivoting
                piv = col
                big = abs(mat[col, col])
                for i in range(col + 1, 8):
                    if abs(mat[i, col]) > big:
                        big = abs(mat[i, col])
                        piv = i
                if piv != col:
                    for j in range(8):
                        tmp = mat[col, j]
                        mat[col, j] = mat[piv, j]
                        mat[piv, j] = tmp
                    tmp = rhs8[col]
                    rhs8[col] = rhs8[piv]
                    rhs8[piv] = tmp
                for i in range(col + 1, 8):
                    fac = mat[i, col] / mat[col, col]
                    for j in range(col, 8):
                        mat[i, j] -= fac * mat[col, j]
                    rhs8[i] -= fac * rhs8[col]
            for i in range(7, -1, -1):
                s = rhs8[i]
                for j in range(i + 1, 8):
                    s -= mat[i, j] * rhs8[j]
                rhs8[i] = s / mat[i, i]
            for i in range(n):
                s = 0.0
                for j in range(8):
                    s += z[i, j] * rhs8[j]
                r[hb + i] += s
        for i in range(n):
            dq = r[hb + i]
            q[i] += dq
            v[i] = a1 * dq - v[i]
    return iout


def _newmark_blocks_kernel(q, v, cols, mval, kval, lb, ub, uinv, z, bidx, bas, bstart, ident,
                           ka, kb, kc, pa, pb, pc, weights, gvec, pidx, ploads, gcols, gval,
                           dspeed, gvp, a1, a2, decim, oidx, out):  # pragma: no cover
    """
    Run `_newmark_kernel` with several low-rank blocks (weights (n_steps + 1, b, 3)).

    Block b acts on the 8 DOFs bidx[b] through the basis columns bas[bstart[b]:bstart[b + 1]]
    (each (8,)): its loss is E_b (w0 KA + w1 KB + w2 KC) E_b', E_b[bidx[b, a], c] = bas[c, a];
    ident[b] marks an identity basis (a crack), whose products are skipped.
    """
    n = q.shape[0]
    hb = lb.shape[1]
    nnz = cols.shape[1]
    nsteps = weights.shape[0] - 1
    m = bas.shape[0]
    nblocks = bstart.shape[0] - 1
    varying = dspeed.shape[0] > 0
    r = np.zeros(n + 2 * hb)  # padded: r[hb + i] is row i
    mat = np.empty((m, m))
    rhsm = np.empty(m)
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
            r[hb + i] = s
        for p in range(pidx.shape[0]):
            r[hb + pidx[p]] += ploads[step, p] + ploads[step + 1, p]
        if varying:
            _gyro_correction(r, hb, v, gcols, gval, dspeed[step], dspeed[step + 1], gvp)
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
                    r[hb + bidx[b, c - lo]] += tc[c]
            else:
                for a in range(8):
                    s = 0.0
                    for c in range(lo, hi):
                        s += bas[c, a] * tc[c]
                    r[hb + bidx[b, a]] += s
        # banded LU solve A y = rhs (unit lower, then upper), in the padded vector
        for i in range(n):
            s = r[hb + i]
            for k in range(hb):
                s -= lb[i, k] * r[i + k]
            r[hb + i] = s
        for i in range(n - 1, -1, -1):
            s = r[hb + i]
            for k in range(1, hb + 1):
                s -= ub[i, k] * r[hb + i + k]
            r[hb + i] = s * uinv[i]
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
                        qc[c] = r[hb + bidx[b, c - lo]]
                else:
                    for c in range(lo, hi):
                        s = 0.0
                        for a in range(8):
                            s += bas[c, a] * r[hb + bidx[b, a]]
                        qc[c] = s
                for c in range(lo, hi):
                    s = 0.0
                    for c2 in range(lo, hi):
                        s += (w0 * ka[c, c2] + w1 * kb[c, c2] + w2 * kc[c, c2]) * qc[c2]
                    for j in range(m):
                        mat[c, j] = -(w0 * pa[c, j] + w1 * pb[c, j] + w2 * pc[c, j])
                    mat[c, c] += 1.0
                    rhsm[c] = s
            for col in range(m):  # Gaussian elimination, partial pivoting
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
                    tmp = rhsm[col]
                    rhsm[col] = rhsm[piv]
                    rhsm[piv] = tmp
                for i in range(col + 1, m):
                    fac = mat[i, col] / mat[col, col]
                    for j in range(col, m):
                        mat[i, j] -= fac * mat[col, j]
                    rhsm[i] -= fac * rhsm[col]
            for i in range(m - 1, -1, -1):
                s = rhsm[i]
                for j in range(i + 1, m):
                    s -= mat[i, j] * rhsm[j]
                rhsm[i] = s / mat[i, i]
            for i in range(n):
                s = 0.0
                for j in range(m):
                    s += z[i, j] * rhsm[j]
                r[hb + i] += s
        for i in range(n):
            dq = r[hb + i]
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
    v_n - (Omega_{n+1} - Omega_ref) G v_{n+1}, goes to the right-hand side with v_{n+1}
    extrapolated as 2 v_n - v_{n-1} (local error O(dt^3): the scheme stays second order; no
    extra solve, one sparse G product per step). The caller refactorises (`set_damping`)
    when |Omega - Omega_ref| grows past its tolerance, which bounds the explicit part.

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
        nb = len(self.blocks)
        bases = [np.asarray(getattr(b, 'basis', np.eye(8)), dtype=float) for b in self.blocks]
        self._bidx = np.array([b.lateral_index for b in self.blocks],
                              dtype=np.int64).reshape(nb, 8)
        self._bas = np.ascontiguousarray(np.vstack([bb.T for bb in bases]) if nb
                                         else np.zeros((0, 8)))
        self._bstart = np.concatenate([[0], np.cumsum([bb.shape[1] for bb in bases])]
                                      ).astype(np.int64)
        m = int(self._bstart[-1])
        self._ident = np.array([bb.shape == (8, 8) and np.array_equal(bb, np.eye(8))
                                for bb in bases], dtype=np.bool_)
        self._single = nb == 1 and self.blocks[0] is self.crack and m == 8 and np.array_equal(
            bases[0], np.eye(8))
        if self._single and not np.array_equal(self._bidx[0], self._bidx[0, 0] + np.arange(8)):
            raise ValueError('crack DOFs must be 8 consecutive lateral indices')
        self._e = np.zeros((n, m))  # E: columns of every block's basis scattered to its DOFs
        for i in range(nb):
            lo, hi = self._bstart[i], self._bstart[i + 1]
            self._e[self._bidx[i], lo:hi] += bases[i]
        self._ka, self._kb, self._kc = (np.zeros((m, m)) for _ in range(3))
        self._pa, self._pb, self._pc = (np.zeros((m, m)) for _ in range(3))
        self._factorise()
        self._kernel = _compiled_kernel if compiled else _newmark_kernel
        self._blocks_kernel = _compiled_blocks_kernel if compiled else _newmark_blocks_kernel

    def _factorise(self):
        """Factorise A = K0 + a0 M + a1 D (banded LU) and redo the Woodbury Z, S and products."""
        eff = self.stiffness + self.a0 * self.mass + self.a1 * self.damping
        self._lb, self._ub, self._uinv = band_lu(eff, self.hb)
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

    def reset_history(self) -> None:
        """Forget v_{n-1} of the speed correction (the next run extrapolates v constant once)."""
        self._has_history = False

    def _set_block(self, i, block):
        """Write block i's rotation terms and their Woodbury products."""
        rows = slice(int(self._bstart[i]), int(self._bstart[i + 1]))
        for k_all, p_all, k in zip((self._ka, self._kb, self._kc),
                                   (self._pa, self._pb, self._pc), block.rotation_terms()):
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
        self._set_block(0, crack)

    def crack_weights(self, angle_rad) -> np.ndarray:
        """(n_steps, 3) weights f(psi) (1, cos 2psi, sin 2psi) at shaft angles phi [rad]."""
        angle = np.atleast_1d(np.asarray(angle_rad, dtype=float))
        if self.crack is None:
            return np.zeros((angle.size, 3))
        return self.crack.weights(angle)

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
            self._kernel(q, v, self._cols, self._mval, self._kval, self._lb, self._ub,
                         self._uinv, self._z, c0, self._ka, self._kb, self._kc, self._pa,
                         self._pb, self._pc, np.ascontiguousarray(weights.reshape(-1, 3))
                         if self.blocks else np.zeros((weights.shape[0], 3)), *tail)
        else:
            self._blocks_kernel(q, v, self._cols, self._mval, self._kval, self._lb, self._ub,
                                self._uinv, self._z, self._bidx, self._bas, self._bstart,
                                self._ident, self._ka,
                                self._kb, self._kc, self._pa, self._pb, self._pc, weights,
                                *tail)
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
