#!/usr/bin/env python3
"""LMIs on the linearised sampled loop that `sampled_lmi.rs` writes (DERIVATION.md §12, "The
linearised sampled loop and an invariant ellipsoid"): an estimate on sampled vertices, not a
certificate.

An invariant ellipsoid {ξᵀXξ ≤ 1} under per-joint box inputs (S-procedure, one diagonal
   multiplier per vertex): for α on a grid,
       [[A_iᵀXA_i − αX, A_iᵀXB_i], [B_iᵀXA_i, B_iᵀXB_i − T_i]] ≤ 0,  α + Σ_j T_i,jj b̄_j² ≤ 1,
   minimising γ with [[γI, C], [Cᵀ, X]] ≥ 0 (C takes e): then ‖e‖ ≤ √γ on the ellipsoid, and
   every trajectory enters it (V_{k+1} − 1 ≤ α (V_k − 1)). The input: w = ℓ_p + the held
   feedforward's change + friction + disturbance, each at its per-joint maximum and free to
   change sign every period, and the noise through the law. `--torque` keeps the feedback
   torque on the ellipsoid within the room the limits leave; `--least-torque E` reports instead
   the least feedback torque an invariant ellipsoid with ‖e‖ ≤ E needs; `--quasi-static` poses it
   around the frozen loop's steady state under ℓ_p (ℓ_p leaves w, the steady state's change per
   period enters; ‖e‖ ≤ √γ + max ‖e*‖); `--simulate RUNS` runs the loop on random vertices with
   bang-bang inputs against the ellipsoid found. The ellipsoid is solved on every `--stride`-th vertex and then checked on all of them (a
   small LMI in T_i per vertex with X fixed; the solver's multipliers are verified by an
   eigenvalue of the block and padded where it is positive, so the checked value is an upper
   bound). The figures reported are X's own: ‖e‖ ≤ √λ_max(C X⁻¹ Cᵀ), the torque rows' extent.
   `--save-x FILE` writes X for `RMC_LMI_X` of sampled_lmi.rs, which steps the arm itself from the
   ellipsoid's boundary. `--target T` solves for α + Σ T b̄² ≤ T < 1 (a margin).

`--load-x x.json --robust` on the vertices of `RMC_LMI_AFFINE=j:N` (sampled_lmi.rs) makes X's
   bound robust over Ψ instead of at drawn plants: per time and box of Ψ (coordinate j cut in N),
   the affine model [Ā B̄](δ) = G(c) + Σ_j δ_j G_j, |δ_j| ≤ 1, with one S-procedure multiplier per
   coordinate (`robust_bound`); beside it the bound at the box's centre, at the corner the
   S-procedure points to, and the model's miss at random corners.

python3 daemon/examples/sampled_lmi.py out.json [--stride 4] [--alphas 0.97,0.98,...] [--torque]
    [--least-torque 0.05] [--quasi-static] [--simulate 40] [--drop friction,lp_max] [--save-x x.json]
    [--load-x x.json] [--rounds 4] [--add 12] [--spread] [--target 0.99] [--robust]
(needs `pip install cvxpy`).
"""
import argparse
import json
import sys

import numpy as np

try:
    import cvxpy as cp
except ImportError:
    sys.exit("sampled_lmi.py needs cvxpy: pip install cvxpy")


import os

VERBOSE = bool(os.environ.get('RMC_LMI_VERBOSE'))
# The bound the solve asks for, α + Σ T b̄² ≤ TARGET (`--target`, 1 for invariance itself; below 1
# it leaves a margin for what the vertices do not cover).
TARGET = 1.0


def load(path):
    with open(path) as f:
        d = json.load(f)
    n = d["n"]
    a = [np.array(v["a_cl"]) for v in d["vertices"]]
    gw = [np.array(v["g_w"]) for v in d["vertices"]]
    g0 = [np.array(v["g_0"]) for v in d["vertices"]]
    return d, n, a, gw, g0


def scaling(d, n):
    """State scaling ξ = S ξ': e in rad, ė in rad/s over μ, u in N·m over k_a μ."""
    k, mu = np.array(d["k_a"]), np.array(d["mu"])
    return np.diag(np.concatenate([np.ones(n), mu, k * mu]))


def solve(prob):
    for solver, opts in (("CLARABEL", {"max_iter": 200}), ("SCS", {"max_iters": 20000})):
        try:
            prob.solve(solver=solver, verbose=VERBOSE, **opts)
            if prob.status in ("optimal", "infeasible", "unbounded"):
                return prob.status
        except cp.error.SolverError:
            continue
    return prob.status


def s_block(x, ai, bi, alpha, t):
    """[[AᵀXA − αX, AᵀXB], [BᵀXA, BᵀXB − T]], symmetrised."""
    blk = cp.bmat([[ai.T @ x @ ai - alpha * x, ai.T @ x @ bi], [bi.T @ x @ ai, bi.T @ x @ bi - cp.diag(t)]])
    return 0.5 * (blk + blk.T)


def invariance(x, a, b, bbar, alpha):
    """{ξᵀXξ ≤ 1} invariant at every vertex (A_i, B_i) for inputs |w_j| ≤ b̄_j (S-procedure)."""
    cons = []
    for ai, bi in zip(a, b):
        t = cp.Variable(bi.shape[1], nonneg=True)
        cons += [s_block(x, ai, bi, alpha, t) << 0, alpha + t @ (bbar**2) <= TARGET]
    return cons


def ellipsoid(a, b, bbar, c, alpha, rows=(), room=()):
    """The invariant ellipsoid of least e-extent; with `rows` (g, u) also max over it of
    |g ξ| ≤ u (the feedback torque within the room the limits leave)."""
    nx = a[0].shape[0]
    x = cp.Variable((nx, nx), symmetric=True)
    g = cp.Variable()
    cons = [x >> 1e-9 * np.eye(nx), cp.bmat([[g * np.eye(c.shape[0]), c], [c.T, x]]) >> 0]
    for gi, ui in zip(rows, room):
        cons.append(cp.bmat([[np.array([[ui**2]]), gi[None, :]], [gi[:, None], x]]) >> 0)
    cons += invariance(x, a, b, bbar, alpha)
    st = solve(cp.Problem(cp.Minimize(g), cons))
    if st != "optimal":
        return None, None, st
    return e_extent(x.value, c), x.value, st


def e_extent(x, c):
    """max ‖Cξ‖ over {ξᵀXξ ≤ 1} = √λ_max(C X⁻¹ Cᵀ), from X itself (not the solver's γ, which
    an inaccurate solve can leave at 0)."""
    return float(np.sqrt(max(np.linalg.eigvalsh(c @ np.linalg.inv(x) @ c.T).max(), 0.0)))


def least_torque(a, b, bbar, c, alpha, rows, room, e_max):
    """The least t such that an invariant ellipsoid with ‖e‖ ≤ e_max keeps every |g ξ| ≤ √t·u:
    the feedback torque such an ellipsoid needs, as a fraction √t of the room."""
    nx = a[0].shape[0]
    x = cp.Variable((nx, nx), symmetric=True)
    t = cp.Variable(nonneg=True)
    cons = [x >> 1e-9 * np.eye(nx), cp.bmat([[e_max**2 * np.eye(c.shape[0]), c], [c.T, x]]) >> 0]
    for gi, ui in zip(rows, room):
        cons.append(cp.bmat([[cp.reshape(t * ui**2, (1, 1), order="C"), gi[None, :]], [gi[:, None], x]]) >> 0)
    cons += invariance(x, a, b, bbar, alpha)
    st = solve(cp.Problem(cp.Minimize(t), cons))
    if st != "optimal":
        return None, None, st
    return np.sqrt(t.value), x.value, st


def bound_at(abar, bw, t, bb2):
    """α + Σ_j t_j b̄_j² for the least α that makes the S-procedure block ⪯ 0 with T = diag(t),
    in X's whitened coordinates (Ā = LᵀAL⁻ᵀ, B̄ = LᵀB, X = LLᵀ): by the Schur complement,
    α = λ_max(ĀᵀĀ + ĀᵀB̄(T − B̄ᵀB̄)⁻¹B̄ᵀĀ) where T ≻ B̄ᵀB̄ (else no α: ∞). Exact for that t, so
    any t gives an upper bound of the least value."""
    r = np.diag(t) - bw.T @ bw
    try:
        lr = np.linalg.cholesky(0.5 * (r + r.T))
    except np.linalg.LinAlgError:
        return np.inf
    q = np.linalg.solve(lr, bw.T @ abar)
    p = abar.T @ abar + q.T @ q
    return float(np.linalg.eigvalsh(0.5 * (p + p.T)).max() + t @ bb2)


def descend(abar, bw, t, bb2, iters=60):
    """A local descent of `bound_at` over t from a pooled t (its gradient where λ_max is simple:
    ∂/∂t_j = b̄_j² − (R⁻¹Qv)_j², v the top eigenvector, R = T − B̄ᵀB̄, Q = B̄ᵀĀ), with
    backtracking; every value it returns is `bound_at`'s, so exact for the t it returns."""
    f = bound_at(abar, bw, t, bb2)
    step = 0.1
    for _ in range(iters):
        if f <= 1.0 or not np.isfinite(f):
            break
        r = np.diag(t) - bw.T @ bw
        qm = bw.T @ abar
        rq = np.linalg.solve(0.5 * (r + r.T), qm)
        pm = abar.T @ abar + qm.T @ rq
        _, vec = np.linalg.eigh(0.5 * (pm + pm.T))
        g = bb2 - (rq @ vec[:, -1]) ** 2
        moved = False
        while step > 1e-8:
            tn = np.maximum(t * np.exp(-step * g * t / max(np.abs(g * t).max(), 1e-300)), 1e-300)
            fn = bound_at(abar, bw, tn, bb2)
            if fn < f:
                t, f, moved = tn, fn, True
                step *= 1.5
                break
            step *= 0.5
        if not moved:
            break
    return f, t


def whitened_multipliers(nx, m, bb2):
    """The small SDP in (α, T) with X fixed, in X's whitened coordinates (X → I, far better
    conditioned than X itself), compiled once: `multipliers(g)` for g = [Ā B̄] solves
    min α + Σ T b̄² s.t. gᵀg − diag(αI, T) ⪯ 0 and returns T a little above the solver's (so that
    T ≻ B̄ᵀB̄ holds strictly), or None where the solver gives none."""
    pp = cp.Parameter((nx + m, nx + m), symmetric=True)
    t = cp.Variable(m, nonneg=True)
    al = cp.Variable(nonneg=True)
    blk = pp - cp.bmat([[al * np.eye(nx), np.zeros((nx, m))], [np.zeros((m, nx)), cp.diag(t)]])
    prob = cp.Problem(cp.Minimize(al + t @ bb2), [0.5 * (blk + blk.T) << 0])

    def multipliers(g):
        v = g.T @ g
        pp.value = 0.5 * (v + v.T)
        st = solve(prob)
        if st not in ("optimal", "optimal_inaccurate") or t.value is None:
            return None
        return np.maximum(t.value, 0.0) * (1 + 1e-7) + 1e-12

    return multipliers


def check(a, b, bbar, x):
    """With X fixed: at each vertex an upper bound of the least α + Σ_j T_jj b̄_j² over α and T
    (≤ 1 where the ellipsoid is invariant there). Each vertex first tries the multipliers that
    worked on earlier ones (`bound_at`: an eigenvalue, exact for them), then `descend` from the
    best of them; where neither gives ≤ 1 the small SDP in (α, T) with X fixed (one parametrised problem compiled once) finds its own, and
    its T joins the pool. The value is `bound_at`'s for the T used, never the solver's."""
    nx, m = a[0].shape[0], b[0].shape[1]
    multipliers = whitened_multipliers(nx, m, bbar**2)
    lo = np.linalg.cholesky(0.5 * (x + x.T))
    lt_inv = np.linalg.inv(lo.T)
    bb2 = bbar**2
    pool, out, solved = [], [], 0
    for i, (ai, bi) in enumerate(zip(a, b)):
        if i % 100 == 0:
            print(f"    checking vertex {i + 1}/{len(a)} ({solved} SDPs so far)", file=sys.stderr, flush=True)
        abar, bw = lo.T @ ai @ lt_inv, lo.T @ bi
        best, best_t = np.inf, None
        for tp in reversed(pool):
            v = bound_at(abar, bw, tp, bb2)
            if v < best:
                best, best_t = v, tp
            if best <= 1.0:
                break
        if best > 1.0 and best_t is not None and np.isfinite(best):
            best, tp = descend(abar, bw, best_t, bb2)
            if best <= 1.0:
                pool.append(tp)
        if best > 1.0:
            tp = multipliers(np.hstack([abar, bw]))
            solved += 1
            if tp is not None:
                val = bound_at(abar, bw, tp, bb2)
                if val < best:
                    best = val
                    pool.append(tp)
        out.append(best)
    print(f"    checked {len(a)} vertices, {solved} small SDPs", file=sys.stderr, flush=True)
    return np.array(out)


def robust_bound(g0, us, vs, dj, t, bb2, m):
    """The S-procedure bound α + Σ t_j b̄_j² made robust over the affine model
    [Ā B̄](δ) = G0 + Σ_j δ_j U_j V_jᵀ, |δ_j| ≤ 1 (X's whitened coordinates), with one scalar
    multiplier d_j per coordinate: with ζ = (z, w) and q_j = δ_j V_jᵀζ (so ‖q_j‖ ≤ ‖V_jᵀζ‖; a
    full block q_j = E ζ, ‖E‖₂ ≤ ε, is U_j = I, V_j = εI of another width),
    ‖G0ζ + Uq‖² ≤ α‖z‖² + Σ t_j w_j² for all (ζ, q) with those bounds if
    ‖G0ζ + Uq‖² + Σ d_j (‖V_jᵀζ‖² − ‖q_j‖²) − α‖z‖² − Σ t_j w_j² ≤ 0 everywhere. Eliminating q
    (R = D − UᵀU ≻ 0) and then w (T − S_ww ≻ 0) leaves α = λ_max(S_zz + S_zw(T − S_ww)⁻¹S_wz),
    S = G0ᵀG0 + V D Vᵀ + G0ᵀU R⁻¹ UᵀG0: exact for (d, t), so an upper bound for any of them.
    Returns the bound, its gradient in (d, t) where λ_max is simple, and the critical (ζ, q)."""
    u = np.hstack(us)
    dr = np.concatenate([np.full(ui.shape[1], x) for ui, x in zip(us, dj)])
    dv = np.concatenate([np.full(vi.shape[1], x) for vi, x in zip(vs, dj)])
    r = np.diag(dr) - u.T @ u
    try:
        cr = np.linalg.cholesky(0.5 * (r + r.T))
    except np.linalg.LinAlgError:
        return np.inf, None, None
    y = np.linalg.solve(cr, u.T @ g0)
    vm = np.hstack(vs)
    sm = g0.T @ g0 + (vm * dv) @ vm.T + y.T @ y
    szz, szw, sww = sm[:m, :m], sm[:m, m:], sm[m:, m:]
    rt = np.diag(t) - sww
    try:
        ct = np.linalg.cholesky(0.5 * (rt + rt.T))
    except np.linalg.LinAlgError:
        return np.inf, None, None
    zz = np.linalg.solve(ct, szw.T)
    pm = szz + zz.T @ zz
    ev, vec = np.linalg.eigh(0.5 * (pm + pm.T))
    v = vec[:, -1]
    w = np.linalg.solve(0.5 * (rt + rt.T), szw.T @ v)
    zeta = np.concatenate([v, w])
    qv = np.linalg.solve(0.5 * (r + r.T), u.T @ g0 @ zeta)
    gd, o = [], 0
    for ui, vi in zip(us, vs):
        k = ui.shape[1]
        gd.append(np.sum((vi.T @ zeta) ** 2) - np.sum(qv[o:o + k] ** 2))
        o += k
    return float(ev[-1] + t @ bb2), np.concatenate([gd, bb2 - w**2]), (zeta, qv)


def robust_descend(g0, us, vs, dj, t, bb2, m, iters=400):
    """A multiplicative descent of `robust_bound` over (d, t) with backtracking; every value it
    returns is `robust_bound`'s for the multipliers it returns."""
    f, g, _ = robust_bound(g0, us, vs, dj, t, bb2, m)
    step, nd = 0.2, len(dj)
    for _ in range(iters):
        if g is None:
            break
        x = np.concatenate([dj, t])
        moved = False
        while step > 1e-10:
            xn = x * np.exp(-step * g * x / max(np.abs(g * x).max(), 1e-300))
            fn, gn, _ = robust_bound(g0, us, vs, xn[:nd], xn[nd:], bb2, m)
            if fn < f:
                dj, t, f, g, moved = xn[:nd], xn[nd:], fn, gn, True
                step *= 1.5
                break
            step *= 0.5
        if not moved:
            break
    return f, dj, t


def low_rank(g, tol=1e-10):
    """G = U Vᵀ with U, V of G's numerical rank (None for G = 0)."""
    u, sv, vt = np.linalg.svd(g, full_matrices=False)
    r = int((sv > tol * max(sv[0], 1e-300)).sum()) if sv.size else 0
    return (u[:, :r] * np.sqrt(sv[:r]), vt[:r].T * np.sqrt(sv[:r])) if r else None


def robust(d, a, b, bbar, x):
    """With X fixed: per time and box of `RMC_LMI_AFFINE`'s layout (sampled_lmi.rs), the bound at
    the box's centre (the check's), the bound robust over the box in the affine model
    (`robust_bound`, from a few starts), the model's miss at the box's random corners
    (‖[Ā B̄]_corner − the affine prediction‖₂), and the affine model's own bound at the corner the
    S-procedure's critical vectors point to (sign of q_jᵀV_jᵀζ). Returns the largest of each and
    those corners as plants."""
    lay = d.get("affine")
    n_t = d["n_times"]
    per = lay["per_box"] if lay else 0
    if not lay or d.get("tube_rad") is not None or len(a) != lay["boxes"] * per * n_t:
        sys.exit("--robust needs the vertices of RMC_LMI_AFFINE=j:N (sampled_lmi.rs), without RMC_LMI_TUBE")
    nx, m = a[0].shape[0], b[0].shape[1]
    lo = np.linalg.cholesky(0.5 * (x + x.T))
    lt_inv = np.linalg.inv(lo.T)
    bb2 = bbar**2
    nc = lay["coordinates"]
    # The check's SDP in (α, T) at one plant, for a start of t.
    multipliers = whitened_multipliers(nx, m, bb2)

    def g_at(p, t):
        i = p * n_t + t
        return np.hstack([lo.T @ a[i] @ lt_inv, lo.T @ b[i]])

    def start_t(g):
        tp = multipliers(g)
        return tp if tp is not None else np.ones(m)

    worst = {"robust": 0.0, "centre": 0.0, "miss": 0.0, "miss_b": 0.0, "corner": 0.0, "with_miss": 0.0}
    corners = []
    for t in range(n_t):
        for bx in range(lay["boxes"]):
            base = bx * per
            g0 = g_at(base, t)
            t0 = start_t(g0)
            centre = bound_at(g0[:, :nx], g0[:, nx:], t0, bb2)
            gj = [(g_at(base + 2 + 2 * j, t) - g_at(base + 1 + 2 * j, t)) / 2 for j in range(nc)]
            fac = [(j, low_rank(gi)) for j, gi in enumerate(gj)]
            fac = [(j, f) for j, f in fac if f is not None]
            us, vs = [f[0] for _, f in fac], [f[1] for _, f in fac]
            # The miss on the state's columns and on the inputs' (ε_A, ε_B).
            miss, miss_b = 0.0, 0.0
            for r, delta in enumerate(lay["corners_delta"][bx]):
                pred = g0 + sum(delta[j] * gj[j] for j in range(nc))
                dg = g_at(base + 1 + 2 * nc + r, t) - pred
                miss = max(miss, float(np.linalg.norm(dg[:, :nx], 2)))
                miss_b = max(miss_b, float(np.linalg.norm(dg[:, nx:], 2)))

            def least(us, vs):
                lam = np.linalg.eigvalsh(np.hstack(us).T @ np.hstack(us)).max()
                best = None
                for c0 in (1.0, 3.0):
                    dj, tt = np.full(len(us), c0 * lam * 1.01), t0.copy()
                    for _ in range(30):
                        if np.isfinite(robust_bound(g0, us, vs, dj, tt, bb2, nx)[0]):
                            break
                        tt = tt * 2 + 1e-6
                    f, dj, tt = robust_descend(g0, us, vs, dj, tt, bb2, nx)
                    if best is None or f < best[0]:
                        best = (f, dj, tt)
                return best

            best = least(us, vs)
            # The model's miss as two more full blocks, E_A z and E_B w with ‖E_A‖₂ ≤ ε_A and
            # ‖E_B‖₂ ≤ ε_B the sampled misses (U = I, V = εI): what the bound would be if the
            # corners sampled held the largest miss (not a bound of it). From the robust
            # multipliers, the new ones large enough that D ≻ UᵀU.
            with_miss = best[0]
            if miss > 0:
                ea = np.vstack([miss * np.eye(nx), np.zeros((m, nx))])
                eb = np.vstack([np.zeros((nx, m)), max(miss_b, 1e-12) * np.eye(m)])
                ue, ve = us + [np.eye(nx), np.eye(nx)], vs + [ea, eb]
                with_miss = np.inf
                for de in 2.0 ** np.arange(1, 20):
                    dj = np.concatenate([best[1] * (1 + 1 / de), [de, de]])
                    for tf in 2.0 ** np.arange(0, 12):
                        tt = best[2] * tf + de * miss_b**2
                        if np.isfinite(robust_bound(g0, ue, ve, dj, tt, bb2, nx)[0]):
                            with_miss = min(with_miss, robust_descend(g0, ue, ve, dj, tt, bb2, nx, iters=2000)[0])
                            break
                    if np.isfinite(with_miss) and de > 64:
                        break
            _, _, crit = robust_bound(g0, us, vs, best[1], best[2], bb2, nx)
            delta, o = np.zeros(nc), 0
            for (j, _), vi in zip(fac, vs):
                k = vi.shape[1]
                delta[j] = np.sign(crit[1][o:o + k] @ (vi.T @ crit[0])) or 1.0
                o += k
            gc = g0 + sum(delta[j] * gj[j] for j in range(nc))
            corner, _ = descend(gc[:, :nx], gc[:, nx:], start_t(gc), bb2)
            # That corner as a plant (RMC_LMI_EXTRA_PLANTS): u = (1 + δ)/2, the split one at its box's end.
            u = [0.5 * (1.0 + x) for x in delta[:-1]]
            u[lay["split"]] = (bx + (delta[lay["split"]] > 0)) / lay["boxes"]
            corners.append({"u": u, "friction": 0.5 * (1.0 + delta[-1]), "time": t, "box": bx,
                            "robust": best[0], "affine_corner": corner})
            for key, v in (("robust", best[0]), ("centre", centre), ("miss", miss), ("miss_b", miss_b), ("corner", corner),
                           ("with_miss", with_miss)):
                worst[key] = max(worst[key], v)
            print(f"    time {t + 1}/{n_t}, box {bx + 1}/{lay['boxes']}: at the centre {centre:.5f}, robust over the box "
                  f"{best[0]:.5f} ({len(us)} coordinates), at the S-procedure's corner {corner:.5f}; the affine model's "
                  f"miss at {lay['corners']} corners ≤ {miss:.4g} (state) / {miss_b:.4g} (inputs), robust with it {with_miss:.5f}",
                  file=sys.stderr, flush=True)
    return worst, corners


def spread(d, a, x):
    """How far apart the vertices are in X's metric: ‖Lᵀ(A_i − A_j)L⁻ᵀ‖₂ (X = LLᵀ, the whitened
    change of the loop) between neighbouring times, between q_d and its tube vertex, and between
    neighbouring plants at one time; the vertices are laid out plant by plant, time by time, each
    followed by its tube vertex when there is one (sampled_lmi.rs). Where vertices could not be
    formed the layout is unknown and nothing is printed."""
    per = 2 if d.get("tube_rad") is not None else 1
    n_p, n_t = d.get("n_plants"), d.get("n_times")
    if n_p is None or n_t is None or len(a) != n_p * n_t * per:
        print(f"  --spread: {len(a)} vertices, not the {n_p} × {n_t} × {per} of a whole layout")
        return
    lo = np.linalg.cholesky(0.5 * (x + x.T))
    lt_inv = np.linalg.inv(lo.T)
    wh = [lo.T @ ai @ lt_inv for ai in a]
    at = lambda p, t: (p * n_t + t) * per
    rows = {"neighbouring times": [], "q_d and its tube vertex": [], "neighbouring plants of Ψ": []}
    for p in range(n_p):
        for t in range(n_t):
            wi = wh[at(p, t)]
            if t + 1 < n_t:
                rows["neighbouring times"].append(np.linalg.norm(wh[at(p, t + 1)] - wi, 2))
            if per == 2:
                rows["q_d and its tube vertex"].append(np.linalg.norm(wh[at(p, t) + 1] - wi, 2))
            if p + 1 < n_p:
                rows["neighbouring plants of Ψ"].append(np.linalg.norm(wh[at(p + 1, t)] - wi, 2))
    print(f"  X's metric: ‖Ā‖₂ up to {max(np.linalg.norm(wi, 2) for wi in wh):.4g}; "
          "the whitened change ‖Lᵀ(A_i − A_j)L⁻ᵀ‖₂ between")
    for k, v in rows.items():
        if v:
            print(f"    {k}: median {np.median(v):.3g}, max {np.max(v):.3g} ({len(v)} pairs)")


def simulate(a, b, x, c, runs, seed=1):
    """Runs of 6000 periods from ξ = 0: inputs at ±their bound (b̄ = 1 after scaling), each sign
    held 1–200 periods, the vertex switched with probability 1 % per period. Returns the largest
    ξᵀXξ (≤ 1 where the ellipsoid holds) and the largest ‖e‖ (a reachable value, below the bound)."""
    rng = np.random.default_rng(seed)
    worst_v, worst_e = 0.0, 0.0
    for _ in range(runs):
        xi = np.zeros(a[0].shape[0])
        i, hold = rng.integers(len(a)), rng.integers(1, 200)
        w = np.sign(rng.standard_normal(b[0].shape[1]))
        for k in range(6000):
            if k % hold == 0:
                w = np.sign(rng.standard_normal(b[0].shape[1]))
            if rng.random() < 0.01:
                i = rng.integers(len(a))
            xi = a[i] @ xi + b[i] @ w
            worst_v, worst_e = max(worst_v, xi @ x @ xi), max(worst_e, np.linalg.norm(c @ xi))
    return worst_v, worst_e


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("json")
    ap.add_argument("--stride", type=int, default=4)
    ap.add_argument("--alphas", default="0.95,0.97,0.98,0.985,0.99,0.995")
    ap.add_argument("--no-check", action="store_true")
    ap.add_argument("--quasi-static", action="store_true",
                    help="around the frozen loop's steady state under ℓ_p (then ‖e‖ ≤ √γ + max ‖e*‖)")
    ap.add_argument("--drop", default="", help="leave parts of w out (lp_max, held, friction, disturbance): a diagnostic")
    ap.add_argument("--least-torque", type=float, metavar="E_MAX",
                    help="instead: the least feedback torque (fraction of the room) of an invariant ellipsoid with ‖e‖ ≤ E_MAX rad")
    ap.add_argument("--rounds", type=int, default=4, help="rounds that add the worst unseen vertices")
    ap.add_argument("--add", type=int, default=12, help="vertices a round adds (the worst unseen)")
    ap.add_argument("--simulate", type=int, default=0, metavar="RUNS",
                    help="after the solve: RUNS runs of 6000 periods with bang-bang inputs at their bounds")
    ap.add_argument("--save-x", metavar="FILE",
                    help="write the ellipsoid found (X in rad, rad/s, N·m; its centre) for sampled_lmi.rs's RMC_LMI_X")
    ap.add_argument("--load-x", metavar="FILE", help="check the X of a --save-x file instead of solving")
    ap.add_argument("--spread", action="store_true",
                    help="print how far apart the vertices are in X's metric (times, tube, plants)")
    ap.add_argument("--target", type=float, default=1.0,
                    help="solve for α + Σ T b̄² ≤ TARGET on the vertices (below 1: a margin)")
    ap.add_argument("--robust", action="store_true",
                    help="with --load-x, on RMC_LMI_AFFINE's vertices: the bound robust over Ψ's boxes in the affine model")
    ap.add_argument("--robust-corners", metavar="FILE", help="with --robust: write the S-procedure's corners as plants")
    ap.add_argument("--torque", action="store_true", help="constrain the feedback torque on the ellipsoid to the limits' room")
    args = ap.parse_args()
    global TARGET
    TARGET = args.target
    if (args.robust or args.robust_corners) and not args.load_x:
        sys.exit("--robust checks a given X: it needs --load-x x.json")
    d, n, a, gw, g0 = load(args.json)
    s = scaling(d, n)
    si = np.linalg.inv(s)
    a_s = [si @ m @ s for m in a]
    print(f"{d['scenario']}: n = {n}, P = {d['period_s']*1e3:.3f} ms, D = {d['latency_s']*1e3:.3f} ms, "
          f"{len(a)} vertices, spectral radius {d['spectral_radius'][0]:.5f}–{d['spectral_radius'][1]:.5f}")
    fmt = lambda v: "[" + ", ".join(f"{x:.3g}" for x in v) + "]"
    print(f"  k_a {fmt(d['k_a'])} N·m·s/rad, μ {fmt(d['mu'])} 1/s")
    print(f"  per joint (N·m): ℓ_p {fmt(d['lp_max'])}, held ff change {fmt(d['held'])}, friction {fmt(d['friction'])}, "
          f"disturbance {fmt(d['disturbance'])}")
    sub = list(range(0, len(a), args.stride))
    # Inputs: w (torque, n) and ν (the noise through the law, n).
    f = [-m[2 * n:, : 2 * n] for m in a]
    nq, nv = np.array(d["n_q"]), np.array(d["n_v"])
    nu = np.max([np.abs(fi) @ np.concatenate([nq, nv]) for fi in f], axis=0)
    c = np.hstack([np.eye(n), np.zeros((n, 2 * n))]) @ s
    drop = set(args.drop.split(",")) if args.drop else set()
    part = lambda key: np.zeros(n) if key in drop else np.array(d[key])
    q = args.quasi_static
    wbar = (0 if q else part("lp_max")) + part("held") + part("friction") + part("disturbance")
    if drop:
        print(f"  left out of w (optimistic, not sound): {', '.join(sorted(drop))}")
    if q:
        print(f"  around the frozen loop's steady state under ℓ_p: max ‖e*‖ {d['e_star_norm']:.4g} rad, "
              f"its change per period ≤ {fmt(d['delta_star'])}")

    def inputs(i):
        cols = [np.vstack([gw[i], np.zeros((n, n))]), np.vstack([-g0[i], -np.eye(n)])]
        if q:
            # The steady state's change: on x, and on the held u through Γ_1 = Γ_w − Γ_0 (with
            # u*_k := −F_{k−1} x*_{k−1} the u-part of ξ − ξ* carries none).
            cols += [np.vstack([np.eye(2 * n), np.zeros((n, 2 * n))]), np.vstack([gw[i] - g0[i], np.zeros((n, n))])]
        return np.hstack(cols)

    bbar = np.concatenate([wbar, nu] + ([np.array(d["delta_star"])] if q else []))
    keep = bbar > 0
    # Each input scaled to its bound (b̄ = 1): inputs of 10⁻⁸ next to 10 stall the solver otherwise.
    bs = [(si @ inputs(i))[:, keep] * bbar[keep][None, :] for i in range(len(a))]
    bbar = np.ones(int(keep.sum()))
    # The room the limits leave the feedback: τ_max − max|T_0| − the noise through the law
    # (− max|u*| around the steady state).
    room = np.array(d["tau_max"]) - np.array(d["ff_max"]) - nu
    if q:
        room = room - np.max([np.abs(np.array(v["xi_star"][2 * n:])) for v in d["vertices"]], axis=0)
    shift = d["e_star_norm"] if q else 0.0
    rows, rooms = [], []
    if args.torque or args.least_torque:
        print(f"  room for the feedback within the limits {fmt(room)} N·m (noise through the law {fmt(nu)} N·m)")
        if np.any(room <= 0):
            print("  no room for feedback within the limits")
            return
        seen = set()
        for fi in f:  # F depends on the time only (the law's), so few distinct ones
            key = np.round(fi, 6).tobytes()
            if key in seen:
                continue
            seen.add(key)
            for j in range(n):
                rows.append(np.concatenate([fi[j] @ s[: 2 * n, : 2 * n], np.zeros(n)]))
                rooms.append(room[j])
    sx = s[: 2 * n, : 2 * n]

    def extent(x):
        """max over the ellipsoid of |e_i| (rad) and |ė_i| (rad/s) (|ξ − ξ*| with --quasi-static)."""
        return np.sqrt(np.maximum(np.diag(sx @ np.linalg.inv(x)[: 2 * n, : 2 * n] @ sx), 0))

    def feedback_on(x):
        """max over the ellipsoid of |F_j x| per joint, over the vertices' F."""
        cov = sx @ np.linalg.inv(x)[: 2 * n, : 2 * n] @ sx
        return np.max([np.sqrt(np.maximum(np.diag(fi @ cov @ fi.T), 0)) for fi in f], axis=0)

    above = None

    def save_x(x, e, alpha, seen_v, final=False):
        """The ellipsoid → --save-x (after the first solve, again after the rounds)."""
        if not args.save_x:
            return
        # ξ' = S⁻¹ξ: ξ'ᵀXξ' = ξᵀ(S⁻¹XS⁻¹)ξ.
        with open(args.save_x, "w") as fh:
            json.dump({"x_phys": (si @ x @ si).tolist(), "quasi_static": q, "e_bound_rad": e, "alpha": alpha,
                       "scenario": d["scenario"], "vertices_solved": len(seen_v), "vertices": len(a),
                       "vertices_above_1": above if final else None}, fh)
        if final:
            print(f"  the ellipsoid → {args.save_x}")

    alphas = [float(x) for x in args.alphas.split(",")]
    if args.least_torque:
        for alpha in alphas:
            fr, x, st = least_torque([a_s[i] for i in sub], [bs[i] for i in sub], bbar, c, alpha, rows, rooms,
                                     args.least_torque - shift)
            if fr is None:
                print(f"  α = {alpha}: no invariant ellipsoid with ‖e‖ ≤ {args.least_torque} rad ({st})")
                continue
            fb = feedback_on(x)
            print(f"  α = {alpha}: an invariant ellipsoid with ‖e‖ ≤ {args.least_torque} rad needs feedback "
                  f"{fr:.3g}× the room: {fmt(fb)} N·m ({fmt(100 * fb / room)} % of the room)")
        return
    best = None
    if args.load_x:
        with open(args.load_x) as fh:
            xd = json.load(fh)
        x_in = s @ np.array(xd["x_phys"]) @ s
        best = (e_extent(x_in, c), x_in, xd.get("alpha", 0.0))
        print(f"  X read from {args.load_x} (not solved)")
        alphas = []
        if args.robust:
            w, corners = robust(d, a_s, bs, bbar, x_in)
            if args.robust_corners:
                with open(args.robust_corners, "w") as fh:
                    json.dump({"plants": corners}, fh)
                print(f"  the S-procedure's corners → {args.robust_corners} (RMC_LMI_EXTRA_PLANTS)")
            print(f"  robust over Ψ in the affine model (X fixed), the largest over times and boxes: {w['robust']:.5f} "
                  f"(at the boxes' centres {w['centre']:.5f}, at the S-procedure's corners {w['corner']:.5f}); "
                  f"the affine model's miss at the corners ≤ {w['miss']:.4g} / {w['miss_b']:.4g} (‖·‖₂ of Ā / B̄, X's coordinates), "
                  f"robust with it as two norm-bounded blocks {w['with_miss']:.5f}")
            return
    for alpha in alphas:
        e, x, st = ellipsoid([a_s[i] for i in sub], [bs[i] for i in sub], bbar, c, alpha, rows, rooms)
        print(f"  α = {alpha}: " + (f"‖e‖ ≤ {e + shift:.4g} rad" if e is not None else st))
        if e is not None and (best is None or e < best[0]):
            best = (e, x, alpha)
    if best is None:
        print("  no invariant ellipsoid on the grid")
        return
    e, x, alpha = best
    fb = feedback_on(x)
    e += shift
    seen_v = list(sub)
    save_x(x, e, alpha, seen_v)
    print(f"  best α = {alpha}: ‖e‖ ≤ {e:.4g} rad on {len(sub)} vertices; feedback torque on the ellipsoid ≤ {fmt(fb)} N·m "
          f"({fmt(100 * fb / room)} % of the room); |ė| ≤ {fmt(extent(x)[n:])} rad/s")
    if args.spread:
        spread(d, a_s, x)
    if args.simulate:
        v, ee = simulate(a_s, bs, x, c, args.simulate)
        print(f"  {args.simulate} simulated runs: max ξᵀXξ {v:.3g} (≤ 1 inside), max ‖e − e*‖ {ee:.4g} rad" if q else
              f"  {args.simulate} simulated runs: max ξᵀXξ {v:.3g} (≤ 1 inside), max ‖e‖ {ee:.4g} rad")
    # The vertices the solve did not see: check them with X fixed; add the worst to the solved
    # set and solve again (a few rounds), until X holds on every vertex.
    rounds, seen_v = 0, list(sub)
    while not args.no_check:
        vals = check(a_s, bs, bbar, x)
        bad = [int(i) for i in np.argsort(-vals) if vals[i] > 1.0]
        above = len(bad)
        which = "the X read" if args.load_x and rounds == 0 else (f"round {rounds}'s X (solved again)" if rounds else "that X")
        print(f"  with {which} on all {len(a)} vertices the least α + Σ T b̄² is at most {vals.max():.5f} ({len(bad)} above 1)")
        if not bad:
            print(f"  {which} invariant on all {len(a)} vertices: ‖e‖ ≤ {e:.4g} rad, feedback ≤ {fmt(100 * feedback_on(x) / room)} % of the room; "
                  f"on the ellipsoid |ė| ≤ {fmt(extent(x)[n:])} rad/s")
            break
        # The worst unseen, those above 1 first and then the nearest to it (the vertices that
        # bind X), `--add` of them.
        new = [int(i) for i in np.argsort(-vals) if int(i) not in seen_v][: args.add]
        if not new or rounds == args.rounds:
            print(f"  NOT invariant on every vertex after {rounds} rounds")
            break
        rounds += 1
        seen_v = sorted(set(seen_v) | set(new))
        e, x2, st = ellipsoid([a_s[i] for i in seen_v], [bs[i] for i in seen_v], bbar, c, alpha, rows, rooms)
        if e is None:
            print(f"  round {rounds} ({len(seen_v)} vertices): {st}")
            break
        x = x2
        e += shift
        print(f"  round {rounds} ({len(seen_v)} vertices): ‖e‖ ≤ {e:.4g} rad")
    save_x(x, e, alpha, seen_v, final=True)


if __name__ == "__main__":
    main()
