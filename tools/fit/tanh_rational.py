"""Fits the rational approximation behind rlbook's float32 tanh (src/math.rs, `tanhf_vec`).

    python3 -m venv /tmp/fitenv && /tmp/fitenv/bin/pip install numpy scipy mpmath
    /tmp/fitenv/bin/python tools/fit/tanh_rational.py [np,nq ...]   (default 5,4)

tanh(x) = x * P(x^2) / Q(x^2) on 0 <= x <= 9 (the float32 code clamps |x| at 9, where tanh is
within one float32 ulp of 1), with P of degree np and Q of degree nq in s = x^2, Q(0) = 1.
The relative error max |P/(g Q) - 1|, g(s) = tanh(sqrt s)/sqrt s computed in 40-digit
arithmetic, is minimised over a dense grid by the differential-correction iteration: each step
is a linear programme (minimise d subject to |P - g Q| <= d g Q_prev on the grid), solved with
HiGHS, in a Chebyshev basis on [0, 81] for conditioning, then converted to monomials in s.
Prints the relative error of the fit and the coefficients (lowest degree first), which
src/math.rs rounds to float32; its unit test measures the float32 evaluation itself.
"""
import sys

import mpmath as mp
import numpy as np
from numpy.polynomial import chebyshev as ch
from numpy.polynomial import polynomial as po
from scipy.optimize import linprog

mp.mp.dps = 40
CAP = 9.0


def target(x):
    return np.array([float(mp.tanh(mp.mpf(v)) / mp.mpf(v)) if v != 0 else 1.0 for v in x])


def fit(n_p, n_q, grid, iters=20):
    s = grid * grid
    u = 2 * s / (CAP * CAP) - 1
    g = target(grid)
    basis_p = np.vstack([ch.chebval(u, np.eye(n_p + 1)[i]) for i in range(n_p + 1)]).T
    basis_q = np.vstack([ch.chebval(u, np.eye(n_q + 1)[j]) for j in range(1, n_q + 1)]).T
    q_prev, best, scale = np.ones_like(u), None, 1e-7
    for _ in range(iters):
        w = g * q_prev * scale
        n_var = n_p + 1 + n_q + 1
        upper = np.hstack([basis_p, -g[:, None] * basis_q, -w[:, None]])
        a_ub = np.vstack([upper, np.hstack([-basis_p, g[:, None] * basis_q, -w[:, None]])])
        b_ub = np.concatenate([g, -g])
        cost = np.zeros(n_var)
        cost[-1] = 1
        bounds = [(None, None)] * (n_var - 1) + [(0, None)]
        res = linprog(cost, A_ub=a_ub, b_ub=b_ub, bounds=bounds, method="highs")
        if res.status != 0:
            break
        p = res.x[: n_p + 1]
        q = np.concatenate([[1.0], res.x[n_p + 1 : -1]])
        pv, qv = ch.chebval(u, p), ch.chebval(u, q)
        if np.any(qv <= 0):
            break
        err = np.max(np.abs(pv / qv / g - 1))
        q_prev = qv
        if best is None or err < best[0]:
            best = (err, p, q)
        scale = max(err, 1e-10)
    return best


def to_monomials(c):
    """Chebyshev coefficients in u = 2 s / CAP^2 - 1 to monomial coefficients in s."""
    lin = np.array([-1.0, 2 / (CAP * CAP)])
    out = np.zeros(1)
    for k, ck in enumerate(ch.cheb2poly(c)):
        out = po.polyadd(out, ck * po.polypow(lin, k))
    return out


def main():
    degrees = [tuple(map(int, a.split(","))) for a in sys.argv[1:]] or [(5, 4)]
    grid = np.unique(np.concatenate([np.linspace(0, CAP, 4000), np.geomspace(1e-3, CAP, 1000)]))
    for n_p, n_q in degrees:
        best = fit(n_p, n_q, grid)
        if best is None:
            print(f"({n_p},{n_q}): no fit")
            continue
        err, p, q = best
        pm, qm = to_monomials(p), to_monomials(q)
        pm, qm = pm / qm[0], qm / qm[0]
        print(f"({n_p},{n_q}) relative error {err:.3e}")
        print("  P:", ", ".join(f"{v:.10e}" for v in pm))
        print("  Q:", ", ".join(f"{v:.10e}" for v in qm))


if __name__ == "__main__":
    main()
