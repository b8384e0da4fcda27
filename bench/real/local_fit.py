"""A second independent reference for the F-16 modes: a local rational-fraction fit, the way a test
engineer checks a mode by hand, with numpy and scipy only (no code of ident, no LSCF).

For each full-grid multisine (9 periods of 8192 samples at 400 Hz, the first a transient), the
FRF of every acceleration over the force is the ratio of the spectra averaged over periods 2-9 at
the excited lines 41..307 (2.002-14.990 Hz), and its standard error sigma is the sample standard
deviation of the eight per-period ratios divided by sqrt(8). The modes are fitted in four local
bands read off the FRF peaks, each band with the modes seen in it (3.0-4.5 Hz: two, 4.6-5.8 Hz:
one, 6.0-8.3 Hz: two, 8.6-10.0 Hz: one). The model of a band is the pole-residue sum over its
modes, with the poles common to the three outputs and, per output, a complex residue per mode and
a complex constant plus a complex slope for the modes outside the band:

    H_o(w) = sum_r [R_or / (iw - l_r) + conj(R_or) / (iw - conj(l_r))] + U_o + V_o (w - w_c) / w_c

The residues and residual terms are solved by weighted linear least squares (weights 1/sigma)
for every trial of the poles, and the poles (f, zeta of each mode) by scipy's least_squares
(variable projection). The frequency is the damped one, Im l / 2 pi, and zeta = -Re l / |l|, as
in ident. The standard deviations are those of the fit, sqrt(diag(s^2 (J^T J)^-1)), with s^2 the
residual variance per degree of freedom; they only describe the noise, not the nonlinear
distortion, which at level 5 is far larger.

Prints one JSON object: per data set the modes (f_hz, zeta, f_std, zeta_std) in frequency order;
`bench/real/reference.json` holds its output under "local_fit".

Usage: python3 bench/real/local_fit.py DATA_DIR      (needs numpy and scipy)
"""
import sys

import numpy as np
import scipy
from scipy.optimize import least_squares

from f16 import LINES, OUTPUTS, PERIOD, FS, period_spectra, print_reference, read_columns

# (band in Hz, the modes seen in it with a starting frequency each)
GROUPS = [((3.0, 4.5), [3.45, 3.9]), ((4.6, 5.8), [5.15]), ((6.0, 8.3), [6.55, 7.25]), ((8.6, 10.0), [9.15])]
ZETA_START = 0.01


def frf(path):
    col = read_columns(path)

    def spectra(x):
        return period_spectra(x)[:, LINES]

    x = spectra(col["force"])
    h, sigma = [], []
    for o in OUTPUTS:
        y = spectra(col[o])
        per_period = y / x
        m = len(per_period)
        h.append(y.mean(axis=0) / x.mean(axis=0))
        spread = np.sum(np.abs(per_period - per_period.mean(axis=0)) ** 2, axis=0) / (m - 1)
        sigma.append(np.sqrt(spread / m))
    return LINES * FS / PERIOD, np.array(h), np.array(sigma)


def pole(f_hz, zeta):
    wd = 2 * np.pi * f_hz
    return complex(-zeta * wd / np.sqrt(1 - zeta * zeta), wd)


def basis(w, poles):
    iw = 1j * w
    cols = []
    for p in poles:
        a, b = 1 / (iw - p), 1 / (iw - np.conj(p))
        cols += [a + b, 1j * (a - b)]  # R = x + iy
    u = (w - w.mean()) / w.mean()
    cols += [np.ones_like(iw), 1j * np.ones_like(iw), u + 0j, 1j * u]
    return np.array(cols).T


def residuals(p, w, h, sigma, n_modes):
    poles = [pole(f, z) for f, z in zip(p[:n_modes], p[n_modes:])]
    b = basis(w, poles)
    out = []
    for ho, so in zip(h, sigma):
        a = b / so[:, None]
        y = ho / so
        ar = np.vstack([a.real, a.imag])
        yr = np.concatenate([y.real, y.imag])
        c, *_ = np.linalg.lstsq(ar, yr, rcond=None)
        out.append(yr - ar @ c)
    return np.concatenate(out)


def modes(path):
    f, h, sigma = frf(path)
    out = []
    for (lo, hi), starts in GROUPS:
        m = (f >= lo) & (f <= hi)
        w = 2 * np.pi * f[m]
        n = len(starts)
        p0 = np.array(starts + [ZETA_START] * n)
        r = least_squares(
            residuals,
            p0,
            args=(w, h[:, m], sigma[:, m], n),
            bounds=([lo] * n + [1e-4] * n, [hi] * n + [0.3] * n),
            x_scale=np.array([0.01] * n + [0.001] * n),
        )
        # Degrees of freedom: real data values less the poles and the linear coefficients.
        n_linear = len(h) * 2 * (n + 2)
        dof = r.fun.size - r.x.size - n_linear
        s2 = float(np.sum(r.fun**2)) / dof
        std = np.sqrt(np.diag(np.linalg.inv(r.jac.T @ r.jac) * s2))
        for i in range(n):
            out.append(
                {
                    "f_hz": float(r.x[i]),
                    "zeta": float(r.x[n + i]),
                    "f_std": float(std[i]),
                    "zeta_std": float(std[n + i]),
                    "band_hz": [lo, hi],
                }
            )
    return out


def main():
    d = sys.argv[1]
    out = {
        "source": "local rational-fraction fits in "
        + ", ".join(f"{lo}-{hi} Hz ({len(s)} mode{'s' if len(s) > 1 else ''})" for (lo, hi), s in GROUPS)
        + ", weights 1/sigma from the period scatter; FRFs by periodic averaging of periods 2-9 "
        f"(bench/real/local_fit.py); numpy {np.__version__}, scipy {scipy.__version__}",
    }
    print_reference(out, modes, d)


if __name__ == "__main__":
    main()
