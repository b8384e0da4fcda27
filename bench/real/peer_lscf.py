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
import sys
import warnings

import numpy as np
import sdypy.EMA as EMA
from sdypy.EMA import stabilization

from f16 import LINES, OUTPUTS, PERIOD, FS, period_spectra, print_reference, read_columns

APPROX_HZ = [3.5, 4.0, 5.2, 6.6, 7.3, 9.2]


def frf(path):
    col = read_columns(path)

    def mean_spectrum(x):
        return period_spectra(x).mean(axis=0)

    x = mean_spectrum(col["force"])
    k = LINES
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
        + "; FRFs by periodic averaging of periods 2-9 (bench/real/peer_lscf.py)"
        + f"; numpy {np.__version__}",
        "approx_hz": APPROX_HZ,
    }
    print_reference(out, modes, d)


if __name__ == "__main__":
    main()
