"""The compiled time step of the nonlinear march (numba): one step, for one case or many.

The Python overhead around the small implicit solve, not the arithmetic, sets the cost of
a step in plain numpy (docs/limits.md), so the whole time loop runs compiled.
:func:`_march_case` is the package's one time step, looped over a case's steps (the
equations in :mod:`aeroplate.aeroelastic.march`); its inputs come as three structured
values instead of positional arrays: :class:`CaseArrays` (each case's start state and
step operators, stacked along a case axis), :class:`SharedArrays` (what the cases share)
and :class:`Outputs`.  :func:`march_cases` loops over cases on one thread, and is the
single march (a batch of one, ``system.march``); :func:`march_batch_kernel` runs it on
several threads at once (:func:`aeroplate.aeroelastic.batch.march_batch`).  Every case of a batch
therefore does the single march's floating-point operations in the same order: the two
are bit-identical.  The numpy oracle of the tests is
:func:`aeroplate.aeroelastic.march.numpy_oracle_march`.

Status codes: 0 completed, 1 Newton did not converge, 2 non-finite state,
3 runaway tip deflection (and ABORTED, 4, for a march stopped by Ctrl-C).  On a
non-zero status the arrays are valid up to the returned step index.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, types
from numba.core import cgutils
from numba.extending import intrinsic

ABORTED = 4
"""Status of a batched case stopped by the abort flag (Ctrl-C); never returned to users."""


@njit(cache=True)
def _solve(Amat, b):
    """Solve Amat x = b by Gaussian elimination with partial pivoting (small n; overwrites)."""
    n = b.shape[0]
    x = b.copy()
    for k in range(n):
        p = k
        big = abs(Amat[k, k])
        for i in range(k + 1, n):
            if abs(Amat[i, k]) > big:
                big = abs(Amat[i, k])
                p = i
        if p != k:
            for j in range(n):
                t = Amat[k, j]
                Amat[k, j] = Amat[p, j]
                Amat[p, j] = t
            t = x[k]
            x[k] = x[p]
            x[p] = t
        piv = Amat[k, k]
        for i in range(k + 1, n):
            f = Amat[i, k] / piv
            if f != 0.0:
                for j in range(k + 1, n):
                    Amat[i, j] -= f * Amat[k, j]
                x[i] -= f * x[k]
    for k in range(n - 1, -1, -1):
        acc = x[k]
        for j in range(k + 1, n):
            acc -= Amat[k, j] * x[j]
        x[k] = acc / Amat[k, k]
    return x


# ----------------------------------------------------------------------------- the step
#
# How the step is computed, for speed (equal to the numpy oracle to round-off):
#
# - matrix-vector products call BLAS (``np.dot(A, x, out)``, what numba lowers ``A @ x``
#   to) into preallocated buffers;
# - the von Karman force and its Jacobian gather their monomials first and apply the
#   coefficients in one BLAS product each (``_force_m``, ``_jacobian_m``);
# - sums of squares and the tip deflection are sequential sums.


@njit(cache=True)
def _force_m(q, idx3, N, mono, out):
    """F_N(q) = N m(q): the 220 cubic monomials m(q) into ``mono``, then one product with
    the coefficients N (n, n_cubic), C order.

    The product is a BLAS call (np.dot, what numba lowers ``N @ m`` to): about 2x faster
    than accumulating the n outputs monomial by monomial, whose stores the compiler cannot
    keep in registers (it cannot prove that ``out`` and ``N`` do not overlap).
    """
    for r in range(idx3.shape[0]):
        mono[r] = q[idx3[r, 0]] * q[idx3[r, 1]] * q[idx3[r, 2]]
    np.dot(N, mono, out)


_PAIRS: dict = {}


def jacobian_pairs(Jc: np.ndarray) -> np.ndarray:
    """Jc (n, n, S) rearranged to (n (n + 1) / 2, S): row p the pair i <= j (row-major).

    Memoized per array (a model's coefficients are read-only and live as long as it):
    every march asks for it, and the rearrangement took 13 us of a 0.5-s march's 2.6 ms.
    """
    hit = _PAIRS.get(id(Jc))
    if hit is not None and hit[0] is Jc:
        return hit[1]
    n = Jc.shape[0]
    iu, ju = np.triu_indices(n)
    pairs = np.ascontiguousarray(Jc[iu, ju, :])
    if not Jc.flags.writeable:  # only what cannot change is kept (and it keeps Jc alive)
        if len(_PAIRS) > 32:
            _PAIRS.clear()
        _PAIRS[id(Jc)] = (Jc, pairs)
    return pairs


@njit(cache=True)
def _jacobian_m(H, q, idx2, JcP, mq, acc, out):
    """out = H + J_N(q) / 2; JcP from :func:`jacobian_pairs`.

    The quadratic monomials into ``mq``, the n (n + 1) / 2 entries of the symmetric
    J_N = JcP mq by one product (BLAS, as in :func:`_force_m`), then both triangles.
    """
    n = q.shape[0]
    for s in range(idx2.shape[0]):
        mq[s] = q[idx2[s, 0]] * q[idx2[s, 1]]
    np.dot(JcP, mq, acc)
    p = 0
    for i in range(n):
        for j in range(i, n):
            out[i, j] = H[i, j] + 0.5 * acc[p]
            if j > i:
                out[j, i] = H[j, i] + 0.5 * acc[p]
            p += 1


@njit(cache=True)
def _hstack2(A, B):
    """[A B] (C order) of two matrices with the same rows."""
    m, na, nb = A.shape[0], A.shape[1], B.shape[1]
    out = np.empty((m, na + nb))
    for i in range(m):  # loops, not slice assignments: the same copies, compiled in far
        for j in range(na):  # less time (numba's broadcasting setitem took seconds)
            out[i, j] = A[i, j]
        for j in range(nb):
            out[i, na + j] = B[i, j]
    return out


@njit(cache=True)
def _hstack3(A, B, C):
    """[A B C] (C order) of three matrices with the same rows (loops, as :func:`_hstack2`)."""
    m, na, nb, nc = A.shape[0], A.shape[1], B.shape[1], C.shape[1]
    out = np.empty((m, na + nb + nc))
    for i in range(m):
        for j in range(na):
            out[i, j] = A[i, j]
        for j in range(nb):
            out[i, na + j] = B[i, j]
        for j in range(nc):
            out[i, na + nb + j] = C[i, j]
    return out


@njit(cache=True)
def _put(dst, offset, src):
    """dst[offset:offset + len(src)] = src, as a loop: the same copy, compiled in far less
    time than numba's broadcasting slice assignment (seconds for each new signature)."""
    for i in range(src.shape[0]):
        dst[offset + i] = src[i]


@njit(cache=True)
def _norm(x):
    """sqrt of the sequential sum of squares (np.sqrt(np.sum(x * x)))."""
    s = 0.0
    for i in range(x.shape[0]):
        s += x[i] * x[i]
    return np.sqrt(s)


@njit(cache=True)
def _lattice_step(gamma, w_next, Winv, Kwk, first, strip, ns, nr, beta, bound, rhs, tmp, out):
    """Gamma' of the full-order lattice, A Gamma' + B Gamma = T w' (docs/model.md section 3.2).

    The wake is a shift register and only the wing vortices are solved for, with the
    inverse of the reduced wing matrix, as :class:`aeroplate.aero.vlm.Propagator`:
    wake'_0 = (Gb - Gb') (+ beta wake_0 if the wake has one row), wake'_r = wake_r-1,
    wake'_last += beta wake_last, and (K_ww - K_w0 S) g' = w' - K_wk wake'|_{wake'_0 = 0} - K_w0 c0.
    """
    nw = w_next.shape[0]
    bound[:] = 0.0
    for i in range(nw):
        bound[strip[i]] += gamma[i]
    for j in range(ns):
        base = nw + j * nr
        for r in range(nr - 1, 0, -1):
            out[base + r] = gamma[base + r - 1]
        out[base + nr - 1] += beta * gamma[base + nr - 1]
        out[base] = 0.0
        if nr == 1:
            bound[j] += beta * gamma[base]
    np.dot(Kwk, out[nw:], tmp)
    for i in range(nw):
        acc = 0.0
        for j in range(ns):
            acc += first[i, j] * bound[j]
        rhs[i] = w_next[i] - tmp[i] - acc
    np.dot(Winv, rhs, tmp)
    for i in range(nw):
        out[i] = tmp[i]
    for j in range(ns):
        out[nw + j * nr] = bound[j]
    for i in range(nw):
        out[nw + strip[i] * nr] -= tmp[i]


class CaseArrays(NamedTuple):
    """The per-case inputs of the compiled march, each stacked along a leading case axis.

    ``q0, v0, a0`` the start state; ``n_steps`` (int64), ``dt`` (s); the step matrices
    ``H, Hinv, Rq, Rv, Ra`` and the aerodynamic update's terms ``A_vn, A_qn, A_vc, A_qc``,
    ``a_const``, ``f_const`` (:class:`~aeroplate.aeroelastic.operators.StepOperators`);
    the gust terms ``Qn, Qc``; the row of the case's first gust step in
    :attr:`SharedArrays.wg` (``wg_start``) and ``has_gust``; ``nonlinear``; the runaway
    tip deflection (m); the normal-wash of the structure ``Ev, Eq`` and of the incidence
    ``w_alpha`` (the structured lattice step's).  A single march is a batch of one.
    """

    q0: np.ndarray
    v0: np.ndarray
    a0: np.ndarray
    n_steps: np.ndarray
    dt: np.ndarray
    H: np.ndarray
    Hinv: np.ndarray
    Rq: np.ndarray
    Rv: np.ndarray
    Ra: np.ndarray
    A_vn: np.ndarray
    A_qn: np.ndarray
    A_vc: np.ndarray
    A_qc: np.ndarray
    a_const: np.ndarray
    f_const: np.ndarray
    Qn: np.ndarray
    Qc: np.ndarray
    wg_start: np.ndarray
    has_gust: np.ndarray
    nonlinear: np.ndarray
    runaway: np.ndarray
    Ev: np.ndarray
    Eq: np.ndarray
    w_alpha: np.ndarray


class SharedArrays(NamedTuple):
    """What every case of a compiled march shares: the aerodynamic propagator ``Pa`` and
    gust maps ``Gn, Gc``; the gust rows of every case ``wg`` (n_rows, n_wing); the von
    Karman monomials and coefficients ``idx3, Nc, idx2, JcP`` (:func:`jacobian_pairs`);
    Newton's ``tol`` and ``max_iter``; the tip shape; the structured lattice step's arrays
    (``structured``; ``Winv, Kwk, first, strip, ns, nr, beta``) and whether the full
    history is kept."""

    Pa: np.ndarray
    Gn: np.ndarray
    Gc: np.ndarray
    wg: np.ndarray
    idx3: np.ndarray
    Nc: np.ndarray
    idx2: np.ndarray
    JcP: np.ndarray
    tol: float
    max_iter: int
    tip: np.ndarray
    structured: bool
    Winv: np.ndarray
    Kwk: np.ndarray
    first: np.ndarray
    strip: np.ndarray
    ns: int
    nr: int
    beta: float
    full_history: bool


class Outputs(NamedTuple):
    """Where a compiled march writes, per case: the histories ``Q, V`` (n_cases, steps + 1,
    n; or one row each when only the tip is kept) or ``TW, TV`` (the tip deflection and
    velocity), the Newton iterations per step, the last state ``q_end, v_end, a_end``, the
    status code and the last step index."""

    Q: np.ndarray
    V: np.ndarray
    TW: np.ndarray
    TV: np.ndarray
    iters: np.ndarray
    q_end: np.ndarray
    v_end: np.ndarray
    a_end: np.ndarray
    status: np.ndarray
    last: np.ndarray


@njit(cache=True)
def _march_case(c, cases, shared, out, abort):
    """Case ``c`` of a compiled march: the one time step of the package, looped.

    From (q0, v0, a0) of :class:`CaseArrays` row c it advances n_steps steps (docs/model.md
    section 6.3), writing into row c of :class:`Outputs`, and sets its status (0 completed,
    1 Newton failed, 2 non-finite state, 3 runaway, ABORTED when ``abort[0]`` was set by
    another thread, Ctrl-C, before a step: reading the flag does not enter the arithmetic)
    and its last step index.  ``structured`` (full-order lattice only) replaces the dense
    a' = Pa a + ... by the lattice step of w' = Ev v' + Eq q' + w_alpha + w_gust'.
    """
    q0, v0, a0, n_steps, dt = cases.q0[c], cases.v0[c], cases.a0[c], cases.n_steps[c], \
        cases.dt[c]
    H, Hinv, Rq, Rv, Ra = cases.H[c], cases.Hinv[c], cases.Rq[c], cases.Rv[c], cases.Ra[c]
    A_vn, A_qn, A_vc, A_qc = cases.A_vn[c], cases.A_qn[c], cases.A_vc[c], cases.A_qc[c]
    a_const, f_const, Qn, Qc = cases.a_const[c], cases.f_const[c], cases.Qn[c], cases.Qc[c]
    wg_off, has_gust, nonlinear = cases.wg_start[c], cases.has_gust[c], cases.nonlinear[c]
    runaway, Ev, Eq, w_alpha = cases.runaway[c], cases.Ev[c], cases.Eq[c], cases.w_alpha[c]
    Pa, Gn, Gc, wg = shared.Pa, shared.Gn, shared.Gc, shared.wg
    idx3, Nc, idx2, JcP = shared.idx3, shared.Nc, shared.idx2, shared.JcP
    tol, max_iter, tip, structured = shared.tol, shared.max_iter, shared.tip, shared.structured
    Winv, Kwk, first, strip = shared.Winv, shared.Kwk, shared.first, shared.strip
    ns, nr, beta, full_history = shared.ns, shared.nr, shared.beta, shared.full_history
    Q, V, TW, TV, iters = out.Q[c], out.V[c], out.TW[c], out.TV[c], out.iters[c]
    q_end, v_end, a_end = out.q_end[c], out.v_end[c], out.a_end[c]
    n = q0.shape[0]
    na = a0.shape[0]
    nw = Ev.shape[0]
    # the products of a step, stacked so that each is one BLAS call:
    #   rhs = [Rq Rv Ra] [q; v; a] + [Qc Qn] [w_k; w_k+1]  (gust rows k, k + 1: contiguous)
    #   a'  = [A_qc A_vc Pa] [q; v; a] + [A_qn A_vn] [q'; v'] + [Gc Gn] [w_k; w_k+1]
    Rs = _hstack3(Rq, Rv, Ra)
    Qs = _hstack2(Qc, Qn)
    wflat = wg.reshape(wg.shape[0] * wg.shape[1])
    if structured:
        Mo = np.zeros((1, 2 * n + na))
        Mn = np.zeros((1, 2 * n))
        Gs = np.zeros((1, 2 * nw))
    else:
        Mo = _hstack3(A_qc, A_vc, Pa)
        Mn = _hstack2(A_qn, A_vn)
        Gs = _hstack2(Gc, Gn)
    st = np.empty(2 * n + na)
    sn = np.empty(2 * n)
    q = q0.copy()
    v = v0.copy()
    a = a0.copy()
    qn = np.empty(n)
    vn = np.empty(n)
    qt = np.empty(n)
    rhs = np.empty(n)
    r = np.empty(n)
    rt = np.empty(n)
    hq = np.empty(n)
    t1 = np.empty(n)
    t2 = np.empty(n)
    fq = np.zeros(n)
    fnew = np.zeros(n)
    J = np.empty((n, n))
    acc = np.empty(JcP.shape[0])
    mq = np.empty(JcP.shape[1])
    mono = np.empty(idx3.shape[0])
    a_new = np.empty(na)
    s1 = np.empty(na)
    s2 = np.empty(na)
    w_next = np.empty(nw)
    wt1 = np.empty(nw)
    wt2 = np.empty(nw)
    bound = np.empty(ns)
    c2dt = 2.0 / dt
    status = 0
    last = n_steps
    if full_history:
        _put(Q[0], 0, q)
        _put(V[0], 0, v)
    else:
        tw = 0.0
        tv = 0.0
        for i in range(n):
            tw += tip[i] * q[i]
            tv += tip[i] * v[i]
        TW[0] = tw
        TV[0] = tv
    if nonlinear:
        _force_m(q, idx3, Nc, mono, fq)
    for k in range(n_steps):
        if abort[0] != 0:
            status = ABORTED
            last = k
            break
        _put(st, 0, q)
        _put(st, n, v)
        _put(st, 2 * n, a)
        np.dot(Rs, st, t1)
        for i in range(n):
            rhs[i] = t1[i] + f_const[i]
        w0 = (wg_off + k) * nw  # gust rows k, k + 1 in wflat
        if has_gust:
            np.dot(Qs, wflat[w0:w0 + 2 * nw], t2)
            for i in range(n):
                rhs[i] += t2[i]
        if nonlinear:
            for i in range(n):
                rhs[i] -= 0.5 * fq[i]
            for i in range(n):
                t1[i] = rhs[i] - 0.5 * fq[i]
            np.dot(Hinv, t1, qn)  # predictor: F_N(q') ~ F_N(q)
            scale = max(_norm(rhs), 1e-300)
            np.dot(H, qn, hq)
            scale = max(scale, _norm(hq))
            converged = False
            _force_m(qn, idx3, Nc, mono, fnew)
            for i in range(n):
                r[i] = hq[i] + 0.5 * fnew[i] - rhs[i]
            rn = _norm(r)
            for it in range(max_iter):
                # the residual floor is set by the largest term of the equation
                if rn / max(scale, 0.5 * _norm(fnew)) < tol:
                    converged = True
                    break
                _jacobian_m(H, qn, idx2, JcP, mq, acc, J)
                dq = _solve(J, r)
                iters[k] = it + 1
                lam = 1.0  # damped Newton: halve the step until the residual decreases
                rtn = 0.0
                for _ in range(12):
                    for i in range(n):
                        qt[i] = qn[i] - lam * dq[i]
                    _force_m(qt, idx3, Nc, mono, fnew)
                    np.dot(H, qt, t1)
                    for i in range(n):
                        rt[i] = t1[i] + 0.5 * fnew[i] - rhs[i]
                    rtn = _norm(rt)
                    if rtn < rn or lam < 1e-3:
                        break
                    lam *= 0.5
                _put(qn, 0, qt)
                _put(r, 0, rt)
                rn = rtn
            if not converged:
                status = 1
                last = k
                break
            _put(fq, 0, fnew)
        else:
            np.dot(Hinv, rhs, qn)
        for i in range(n):
            vn[i] = c2dt * (qn[i] - q[i]) - v[i]
        if structured:
            np.dot(Ev, vn, wt1)
            np.dot(Eq, qn, wt2)
            for i in range(nw):
                w_next[i] = wt1[i] + wt2[i] + w_alpha[i]
            if has_gust:
                for i in range(nw):
                    w_next[i] += wflat[(wg_off + k + 1) * nw + i]
            _lattice_step(a, w_next, Winv, Kwk, first, strip, ns, nr, beta, bound, wt1, wt2,
                          a_new)
        else:
            _put(sn, 0, qn)
            _put(sn, n, vn)
            np.dot(Mo, st, a_new)
            np.dot(Mn, sn, s1)
            for j in range(na):
                a_new[j] += s1[j] + a_const[j]
            if has_gust:
                np.dot(Gs, wflat[w0:w0 + 2 * nw], s2)
                for j in range(na):
                    a_new[j] += s2[j]
        _put(a, 0, a_new)
        _put(q, 0, qn)
        _put(v, 0, vn)
        tw = 0.0
        for i in range(n):
            tw += tip[i] * q[i]
        if full_history:
            _put(Q[k + 1], 0, q)
            _put(V[k + 1], 0, v)
        else:
            tv = 0.0
            for i in range(n):
                tv += tip[i] * v[i]
            TW[k + 1] = tw
            TV[k + 1] = tv
        finite = True
        for i in range(n):
            if not (np.isfinite(q[i]) and np.isfinite(v[i])):
                finite = False
        if not finite:
            status = 2
            last = k + 1
            break
        if abs(tw) > runaway:
            status = 3
            last = k + 1
            break
    _put(q_end, 0, q)
    _put(v_end, 0, v)
    _put(a_end, 0, a)
    out.status[c] = status
    out.last[c] = last


@intrinsic
def _take_next(typingctx, counter):
    """counter[0] += 1 as one atomic operation; returns the value before (int64).

    What lets the batch's threads take the cases one at a time from a shared queue.
    """
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64
            and counter.ndim == 1):
        return None  # an 8-byte add on anything else would write out of bounds
    sig = types.int64(counter)

    def codegen(context, builder, signature, args):
        aryty = signature.args[0]
        ary = context.make_array(aryty)(context, builder, args[0])
        ptr = cgutils.get_item_pointer(context, builder, aryty, ary,
                                       [context.get_constant(types.intp, 0)])
        return builder.atomic_rmw("add", ptr, context.get_constant(types.int64, 1), "seq_cst")

    return sig, codegen


@njit(cache=True, nogil=True)
def march_cases(order, taken, cases, shared, out, abort):
    """One worker: takes the next case of ``order`` from the shared counter ``taken`` and
    marches it with :func:`_march_case`, until none is left.

    Called alone it is the single march (``order = [0]``: a batch of one); each thread of
    :func:`march_batch_kernel` runs it (the same per-case loop: bit-identical results).
    """
    while True:
        j = _take_next(taken)
        if j >= order.shape[0]:
            return
        _march_case(order[j], cases, shared, out, abort)


_WORKERS: dict = {}


def _on_worker_thread(job, threads: int):
    """Run ``job()`` on one of this process's batch worker threads (at least ``threads``
    of them, kept: :func:`aeroplate.aeroelastic.interruptible.kept_threads`); an Event set
    when it has finished.  Daemon threads fed by a queue, not a ``concurrent.futures``
    pool, whose exit hook shuts it down when the main thread ends (a batch from a thread
    still running then could not start) and waits for its threads at exit."""
    import threading

    from .interruptible import kept_threads

    finished = threading.Event()

    def run():
        try:
            job()
        finally:
            finished.set()

    kept_threads(_WORKERS, threads, "aeroplate-march").put(run)
    return finished


def _wait_for(events, abort) -> None:
    """Wait until every event is set; an exception meanwhile (a Ctrl-C) sets ``abort[0]``,
    which stops the workers before their next step, and is raised once they have."""
    pending = None
    for event in events:
        while True:
            try:
                event.wait()
                break
            except BaseException as exc:
                abort[0] = 1
                pending = pending or exc
    if pending is not None:
        raise pending


def march_batch_kernel(n_workers, order, taken, cases, shared, out, abort):
    """Many cases of one system; ``n_workers`` worker threads take them one at a time.

    Each worker (:func:`march_cases`, compiled without the GIL) takes the next case of
    ``order`` (longest predicted first) when it has finished the last: cases that stop
    early (a runaway, a failed Newton solve) then do not leave one thread idle while
    another still has a queue, as a fixed split of the cases did.  Each case runs alone
    through :func:`_march_case`, so which thread runs it does not change its arithmetic.
    A case that fails (status != 0) stops alone.  ``abort[0]``, set by another thread
    (Ctrl-C), stops every case before its next step (status ABORTED).  ``taken`` is the
    shared counter, an int64 array of one zero (made by the caller).

    The workers are Python threads (this one and n_workers - 1 kept for the process), not
    a numba parallel loop: the same calls of the same compiled function, without compiling
    a parallel kernel (22-25 s of a first run's compilation, on top of
    :func:`march_cases`) and without launching an OpenMP parallel region (a process
    forked from one that had launched one was terminated at its next).  An exception in
    any worker, or while starting them, stops the others and is raised once every worker
    has returned.
    """
    args = (order, taken, cases, shared, out, abort)
    failures: list = []

    def work():
        try:
            march_cases(*args)
        except BaseException as exc:  # raised in the calling thread, below
            abort[0] = 1  # the other workers stop before their next step
            failures.append(exc)

    started = []
    try:
        for _ in range(n_workers - 1):
            started.append(_on_worker_thread(work, n_workers - 1))
        work()
    except BaseException:  # e.g. a thread that could not be started
        abort[0] = 1
        raise
    finally:
        _wait_for(started, abort)
    if failures:
        raise failures[0]
