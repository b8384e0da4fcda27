"""The independent reference for the F-16 modes: sdypy-EMA's LSCF (orders up to 100) on FRFs made
here by periodic averaging, with no code of ident.

For each full-grid multisine (9 periods of 8192 samples at 400 Hz, the first a transient), the
FRF of every acceleration over the force is the ratio of their spectra averaged over periods 2-9
at the excited lines 41..307 (2.002-14.990 Hz). sdypy-EMA fits LSCF poles up to order 100 and marks
them stable by its own criteria (frequency within 0.1 %, damping within 5 % of the previous
order); for each of the approximate frequencies a test engineer reads off the FRF peaks (3.5,
4.0, 5.2, 6.6, 7.3, 9.2 Hz), the stable poles of orders 30-100 within 4 % of it form its cluster,
and the mode is the median f and zeta of the cluster (sdypy's own `select_closest_poles` widens
its search to +-2 Hz, which merges the close modes of this structure). Prints one JSON object: per data set the
modes (f_hz, zeta) in that order; `bench/real/reference.json` is its output.

Usage: python3 bench/real/peer_lscf.py DATA_DIR > bench/real/reference.json
(needs numpy and sdypy-EMA 0.31: pip install sdypy-EMA==0.31.0)
"""
import json
import os
import sys
import warnings

import numpy as np
import sdypy.EMA as EMA
from sdypy.EMA import stabilization

FS = 400.0
PERIOD = 8192
LINES = range(41, 308)
APPROX_HZ = [3.5, 4.0, 5.2, 6.6, 7.3, 9.2]
OUTPUTS = ["acc_exc", "acc_wing", "acc_payload"]


def frf(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1)
    col = {name: data[:, i] for i, name in enumerate(header)}
    n_periods = len(data) // PERIOD

    def mean_spectrum(x):
        periods = x[PERIOD : n_periods * PERIOD].reshape(n_periods - 1, PERIOD)
        return np.fft.rfft(periods, axis=1).mean(axis=0)

    x = mean_spectrum(col["force"])
    k = np.array(list(LINES))
    h = np.array([mean_spectrum(col[o])[k] / x[k] for o in OUTPUTS])
    return k * FS / PERIOD, h


def modes(path):
    f, h = frf(path)
    model = EMA.Model(
        frf=h, freq=f, lower=f[0], upper=f[-1], pol_order_high=100, frf_type="accelerance"
    )
    model.get_poles(show_progress=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        fn, xi, test_fn, test_xi = stabilization._stabilization(
            model.all_poles, model.n_bands * model.pol_order_high, err_fn=0.001, err_xi=0.05
        )
    stable = (test_fn > 0) & (test_xi > 0) & (xi > 0)
    orders = np.arange(fn.shape[1])[None, :] * np.ones_like(fn)
    out = []
    for a in APPROX_HZ:
        sel = stable & (np.abs(fn - a) < 0.04 * a) & (orders >= 30)
        out.append(
            {
                "f_hz": float(np.median(fn[sel])) if sel.any() else None,
                "zeta": float(np.median(xi[sel])) if sel.any() else None,
                "stable_poles": int(sel.sum()),
            }
        )
    return out


def main():
    d = sys.argv[1]
    out = {
        "source": "sdypy-EMA 0.31.0 LSCF up to order 100; median of its stable poles of orders "
        "30-100 within 4 % of "
        + ", ".join(f"{a} Hz" for a in APPROX_HZ)
        + "; FRFs by periodic averaging of periods 2-9 (bench/real/peer_lscf.py)",
        "approx_hz": APPROX_HZ,
    }
    for name in ["f16_fullmsine_L3", "f16_fullmsine_L5"]:
        out[name] = modes(os.path.join(d, name + ".csv"))
    json.dump(out, sys.stdout, indent=2)
    print()


if __name__ == "__main__":
    main()
