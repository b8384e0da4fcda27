"""The identify fit benchmark done the way a scipy user would do it.

The same job as `identify/benches/fit.rs`: the three-mass chain (bodies 3.35, 3.35, 15.88 kg on
links k1, k2, k3 with viscous damping b_i = 2 zeta_i sqrt(k_i m_i), base excitation), its 3x3 FRF
written in numpy (Z = K + i w B - w^2 M, r = (k1 + i w b1) e_1, X = Z^-1 r, batched solve over
all lines), the same weighted complex-log residuals (w = 1/rel_err; ln|H_model| - ln|H_meas| and
the wrapped phase difference), the same reweighting passes (w = |H_model|/(rel_err |H_meas|) with
|H_model| clamped to a factor 3 of |H_meas|, refitted until no parameter moves by more than 1 % of
its standard deviation, at most 4 passes), the same parameters (x = ln(k/k_nominal), ln(zeta/zeta_nominal))
and bounds, from the same start (the values after ident's modal start), with
`scipy.optimize.least_squares` (method "trf" for the bounds, 2-point finite-difference Jacobian,
default tolerances). Data from `cargo run --release -p identify --example write_fit_data -- DIR`.
Prints one JSON line with the median time of several repetitions.

Usage: python3 scipy_fit.py DIR [REPS]
"""
import json
import os
import sys
import time

import numpy as np
import scipy
from scipy.optimize import least_squares


def load(d):
    with open(os.path.join(d, "fit_data.json")) as fh:
        return json.load(fh)


def frf(k, zeta, m, w):
    """H[output, line] of the 3-mass chain for base input."""
    b = 2.0 * zeta * np.sqrt(k * m)
    n = len(w)
    kk = np.zeros((3, 3))
    bb = np.zeros((3, 3))
    for i in range(3):
        for mat, v in ((kk, k[i]), (bb, b[i])):
            mat[i, i] += v
            if i > 0:
                mat[i - 1, i - 1] += v
                mat[i - 1, i] -= v
                mat[i, i - 1] -= v
    z = (kk[None, :, :] + 1j * w[:, None, None] * bb[None, :, :]
         - (w ** 2)[:, None, None] * np.diag(m)[None, :, :])
    r = np.zeros((n, 3, 1), dtype=complex)
    r[:, 0, 0] = k[0] + 1j * w * b[0]
    return np.linalg.solve(z, r)[:, :, 0].T


def main():
    d = sys.argv[1]
    reps = int(sys.argv[2]) if len(sys.argv) > 2 else 5
    data = load(d)
    m = np.array(data["masses_kg"])
    k0 = np.array(data["k_nominal_n_per_m"])
    z0 = np.array(data["zeta_nominal"])
    w = 2.0 * np.pi * np.array(data["f_hz"])
    outs = [c["output_index"] for c in data["channels"]]
    h = np.array([np.array(c["re"]) + 1j * np.array(c["im"]) for c in data["channels"]])
    wt = 1.0 / np.array([c["rel_err"] for c in data["channels"]])
    ln_meas = np.log(np.abs(h)) + 1j * np.angle(h)
    flo, fhi = data["factor_bounds"]
    dlo, dhi = data["damping_bounds"]
    lower = np.r_[np.full(3, np.log(flo)), np.log(dlo / z0)]
    upper = np.r_[np.full(3, np.log(fhi)), np.log(dhi / z0)]
    x0 = np.r_[np.log(np.array(data["start_k_n_per_m"]) / k0),
               np.log(np.array(data["start_zeta"]) / z0)]

    def model(x):
        return frf(k0 * np.exp(x[:3]), z0 * np.exp(x[3:]), m, w)[outs]

    def residuals(x, wt):
        hm = model(x)
        dl = np.log(np.abs(hm)) - ln_meas.real
        dp = np.angle(hm / h)
        return np.concatenate([(wt * dl).ravel(), (wt * dp).ravel()])

    def fit():
        sol = least_squares(residuals, x0, jac="2-point", bounds=(lower, upper), method="trf",
                            args=(wt,))
        for _ in range(4):
            meas = np.abs(h)
            hm = np.clip(np.abs(model(sol.x)), meas / 3.0, meas * 3.0)
            w_new = wt * hm / meas
            prev = sol.x
            sol = least_squares(residuals, prev, jac="2-point", bounds=(lower, upper),
                                method="trf", args=(w_new,))
            sd = np.sqrt(np.diag(np.linalg.inv(sol.jac.T @ sol.jac)))
            if np.all(np.abs(sol.x - prev) <= 0.01 * sd):
                break
        return sol

    times = []
    sol = None
    for _ in range(reps):
        t = time.perf_counter()
        sol = fit()
        times.append(time.perf_counter() - t)
    k_fit = k0 * np.exp(sol.x[:3])
    z_fit = z0 * np.exp(sol.x[3:])
    print(json.dumps({
        "bench": "scipy-fit",
        "scipy_s": float(np.median(times)),
        "reps": reps,
        "nfev": int(sol.nfev),
        "cost": float(sol.cost),
        "ident_cost": data["ident_cost"],
        "max_rel_diff_k_vs_ident": float(np.max(np.abs(k_fit / np.array(data["ident_k_n_per_m"]) - 1))),
        "max_rel_diff_zeta_vs_ident": float(np.max(np.abs(z_fit / np.array(data["ident_zeta"]) - 1))),
        "numpy": np.__version__,
        "scipy": scipy.__version__,
    }))


if __name__ == "__main__":
    main()
