"""Is the weak F-16 mode near 6.5 Hz visible in the level-3 sine sweep, and what does it take to
extract it?  (numpy + scipy only; no code of ident is run, parts of it are re-implemented.)

Data: DATA_DIR/f16_sinesw_L3.csv (down-sweep 15 -> 2 Hz at 0.05 Hz/s, 28.8 N, 400 Hz; the trailing
zero rows from 107 261 on are dropped) and DATA_DIR/f16_fullmsine_L3.csv (full-grid multisine,
9 x 8192 samples; periods 2..9 averaged as bench/real/f16.py does).

What it computes and prints as one JSON object:

1. `frf_at_6p5`: H = FFT(acc)/FFT(force) over the whole sweep record (fine grid, 400/107261 Hz =
   0.0037 Hz) against the multisine FRF: |H| and phase at the 6.5 Hz peak, the phase excursion.
2. `noise`: the sweep FRF's error near 6.5 Hz, three ways: (a) second differences of the fine
   FRF (white-in-frequency part only), (b) from the residual e = y - h_K*x of ident's own
   deconvolution (the same formula, on the fine grid: |E|/|X|; includes the correlated nonlinear
   residual), (c) the output spectrum outside the swept band (16-20 Hz) over |X| in band; and the
   tool-grid sigma and SNR |H|/sigma at the mode peaks (a numpy replica of
   dsp/src/sweep.rs::sweep_run_frfs: H_raw, kept IR length K, window, residual-based sigma).
3. `local_fits`: the weighted pole-residue fit of bench/real/local_fit.py (poles common to the
   3 outputs, complex residue per mode and output, complex constant + slope) in 6.0-8.3 Hz with
   two modes, and in 6.2-6.9 Hz with one mode, on: the multisine (1/sigma from the period
   scatter), the fine sweep FRF (1/sigma from (a); and unit weights), ident's-grid sweep FRF
   (1/sigma of ident). Per mode f, zeta, |residue| per output and its peak contribution
   |R/(i w_d - l) + conj|.
4. `time_windows`: the FRF from only part of the record (Tukey-windowed, zero-padded), the part
   given by the instantaneous frequency f(t) = 15.183 - 0.04994 t (fitted to the force's Hilbert
   phase), compared with the full-record FRF at 6.2-6.9 Hz (relative RMS difference); and the
   peak of a demodulated (stepped-sine-like, quasi-stationary) FRF H(f_inst).
5. `residual_by_time`: where in time the residual energy at 6.45-6.65 Hz comes from (smooth
   partition of unity of e: the torsion passage, the 2nd/3rd-harmonic times, ambient).
6. `lscf_6p5`: a plain LSCF (common denominator, z-domain, dt = 1/(2 f_max), w = |H|/sigma like
   ident) on ident's-grid sweep FRF, 2-15 Hz, and per order the pole near 6.55 Hz and whether
   it is stable against the previous order (f 1 %, zeta 30 %, MAC 0.85, ident's tolerances):
   with ident's sigma (orders 2-40 and 2-60) and with a frequency-flat sigma per output.

Usage: python3 f16_sweep_65hz.py DATA_DIR        (about 1 min on one core)
"""
import json
import os
import sys

import numpy as np
import scipy
from scipy.optimize import least_squares
from scipy.signal import butter, hilbert, sosfiltfilt
from scipy.signal.windows import tukey

from f16 import read_columns as read
from local_fit import basis, pole

FS = 400.0
PERIOD = 8192
LINES = np.arange(41, 308)
OUT = ["acc_exc", "acc_wing", "acc_payload"]
N_SWEEP = 107261  # acc_wing, acc_payload, voltage are exactly zero from this row on


# ---------------------------------------------------------------- FRFs
def msine_frf(col):
    def sp(x):
        return np.fft.rfft(x[PERIOD:].reshape(-1, PERIOD), axis=1)[:, LINES]

    x = sp(col["force"])
    h, s = [], []
    for o in OUT:
        y = sp(col[o])
        pp = y / x
        m = len(pp)
        h.append(y.mean(0) / x.mean(0))
        s.append(np.sqrt(np.sum(abs(pp - pp.mean(0)) ** 2, 0) / (m - 1) / m))
    return LINES * FS / PERIOD, np.array(h), np.array(s)


def d2_sigma(h, half=27):
    """sigma of complex white-in-frequency noise from second differences, running median."""
    from scipy.ndimage import median_filter

    d2 = np.zeros_like(h)
    d2[:, 1:-1] = h[:, :-2] - 2 * h[:, 1:-1] + h[:, 2:]
    return np.sqrt(median_filter(abs(d2) ** 2 / 6, size=(1, 2 * half + 1)) / np.log(2))


# ------------------------------------------- replica of dsp/src/sweep.rs::sweep_run_frfs
def band_taper(f, lo, hi):
    lo0, hi1 = lo / np.sqrt(2), hi * np.sqrt(2)
    w = np.zeros_like(f)
    w[(f >= lo) & (f <= hi)] = 1
    m = (f < lo) & (f > lo0)
    w[m] = 0.5 - 0.5 * np.cos(np.pi * (f[m] - lo0) / (lo - lo0))
    m = (f > hi) & (f < hi1)
    w[m] = 0.5 + 0.5 * np.cos(np.pi * (f[m] - hi) / (hi1 - hi))
    return w


def ir_window(k):
    pre = k // 4
    keep = k - pre
    fade = max(keep // 10, 1)
    j = np.arange(k)
    w = np.ones(k)
    fe = keep - 1 - j
    m = (j < keep) & (fe < fade)
    w[m] = 0.5 - 0.5 * np.cos(np.pi * fe[m] / fade)
    m = j >= keep
    w[m] = 0.5 - 0.5 * np.cos(np.pi * (j[m] - keep) / pre)
    return w


def tool_sweep(x, ys, band=(2.0, 15.0)):
    L = len(x)
    n = int(2 ** np.ceil(np.log2(2 * L)))
    X = np.fft.rfft(x, n)
    lam = 1e-10 * np.max(abs(X) ** 2)
    fn = np.arange(len(X)) * FS / n
    tap = band_taper(fn, *band)
    raw = [np.fft.irfft(np.fft.rfft(y, n) * np.conj(X) / (abs(X) ** 2 + lam) * tap, n) for y in ys]
    limit = max(int(0.25 * L), 256)
    sm = max(limit // 100, 1)
    decay = 0
    for h in raw:
        floor = np.median(h[L // 4 : L // 2] ** 2)
        c = np.convolve(h[:limit] ** 2, np.ones(sm))[:limit] / np.minimum(np.arange(limit) + 1, sm)
        above = np.nonzero(c > 4 * floor)[0]
        decay = max(decay, above[-1] + 1 if len(above) else 0)
    k = int(2 ** np.ceil(np.log2(max(2 * decay, 256))))
    while k > 256 and k > limit:
        k //= 2
    w = ir_window(k)
    pre = k // 4
    sw2 = np.sum(w**2)
    ldf = FS / k
    hk, sk, resid = [], [], []
    for h, y in zip(raw, ys):
        short = np.concatenate([w[: k - pre] * h[: k - pre], w[k - pre :] * h[n - pre :]])
        hk.append(np.fft.rfft(short))
        long = np.zeros(n)
        long[: k - pre] = short[: k - pre]
        long[n - pre :] = short[k - pre :]
        e = y - np.fft.irfft(np.fft.rfft(long) * X, n)[:L]
        resid.append(e)
        ratio = abs(np.fft.rfft(e, n)) ** 2 / (abs(X) ** 2 + lam)
        s = []
        for j in range(k // 2 + 1):
            ff = j * ldf
            lo = max(int(np.ceil((ff - 0.5 * ldf) * n / FS)), 0)
            hi = min(int(np.floor((ff + 0.5 * ldf) * n / FS)), len(ratio) - 1)
            s.append(sw2 / L * ratio[min(lo, hi) : hi + 1].mean() * L / (L - min(k, L - 1)))
        sk.append(np.sqrt(s))
    return dict(f=np.fft.rfftfreq(k, 1 / FS), H=np.array(hk), S=np.array(sk), K=k, decay=decay,
                resid=np.array(resid), X=X, n=n)


# ------------------------------------------------ local fit (as bench/real/local_fit.py)
def solve(p, w, h, s, n):
    poles = [pole(f, z) for f, z in zip(p[:n], p[n:])]
    b = basis(w, poles)
    out, coef = [], []
    for ho, so in zip(h, s):
        a = b / so[:, None]
        y = ho / so
        ar = np.vstack([a.real, a.imag])
        yr = np.concatenate([y.real, y.imag])
        c, *_ = np.linalg.lstsq(ar, yr, rcond=None)
        out.append(yr - ar @ c)
        coef.append(c)
    return np.concatenate(out), np.array(coef), poles


def local_fit(f, h, s, lo, hi, starts):
    m = (f >= lo) & (f <= hi)
    w = 2 * np.pi * f[m]
    n = len(starts)
    r = least_squares(lambda p: solve(p, w, h[:, m], s[:, m], n)[0], np.array(list(starts) + [0.01] * n),
                      bounds=([lo] * n + [1e-4] * n, [hi] * n + [0.3] * n),
                      x_scale=np.array([0.01] * n + [0.001] * n))
    _, coef, poles = solve(r.x, w, h[:, m], s[:, m], n)
    dof = r.fun.size - r.x.size - len(h) * 2 * (n + 2)
    s2 = float(np.sum(r.fun**2)) / dof
    std = np.sqrt(np.diag(np.linalg.inv(r.jac.T @ r.jac) * s2))
    modes = []
    for i in range(n):
        R = coef[:, 2 * i] + 1j * coef[:, 2 * i + 1]
        lam = poles[i]
        iw = 1j * lam.imag
        peak = abs(R / (iw - lam) + np.conj(R) / (iw - np.conj(lam)))
        modes.append(dict(f_hz=round(float(r.x[i]), 4), zeta=round(float(r.x[n + i]), 5),
                          f_std=round(float(std[i]), 4), zeta_std=round(float(std[n + i]), 5),
                          abs_residue=[round(float(v), 5) for v in abs(R)],
                          peak_contribution=[round(float(v), 4) for v in peak]))
    return dict(band_hz=[lo, hi], lines=int(m.sum()), chi2_per_dof=float("%.3g" % s2), modes=modes)


# ------------------------------------------------------------------ LSCF
def lscf(f, H, W, orders):
    dt = 1 / (2 * f.max())
    z = np.exp(1j * 2 * np.pi * f * dt)
    Z = z[:, None] ** np.arange(max(orders) + 1)[None, :]
    out = {}
    for n in orders:
        M = np.zeros((n + 1, n + 1))
        RS = []
        for h, wt in zip(H, W):
            G = wt[:, None] * Z[:, : n + 1]
            U = -(wt * h)[:, None] * Z[:, : n + 1]
            R, S, T = (G.conj().T @ G).real, (G.conj().T @ U).real, (U.conj().T @ U).real
            RiS = np.linalg.solve(R, S)
            M += T - S.T @ RiS
            RS.append(RiS)
        alpha = np.concatenate([np.linalg.solve(M[:n, :n], -M[:n, n]), [1.0]])
        beta = [-r @ alpha for r in RS]
        r = np.roots(alpha[::-1]).astype(complex)
        lam = np.log(r) / dt
        k = lam.imag > 0
        r, lam = r[k], lam[k]
        fr, zr = lam.imag / 2 / np.pi, -lam.real / abs(lam)
        k = (zr > 0) & (zr < 0.5) & (fr >= f.min()) & (fr <= f.max())
        shapes = np.array([[np.polyval(b[::-1], zz) for b in beta] for zz in r[k]])
        out[n] = (fr[k], zr[k], shapes)
    return out


def mac(a, b):
    return abs(np.vdot(a, b)) ** 2 / (np.vdot(a, a).real * np.vdot(b, b).real)


def track(P, fc, win=0.04):
    rows, prev, nst = [], None, 0
    for n in sorted(P):
        fr, zr, sh = P[n]
        k = np.nonzero(abs(fr - fc) / fc < win)[0]
        if len(k):
            i = k[np.argmin(abs(fr[k] - fc))]
            st = None
            if prev is not None and len(prev[0]):
                j = np.argmin(abs(prev[0] - fr[i]))
                st = [bool(abs(prev[0][j] - fr[i]) / fr[i] < 0.01), bool(abs(prev[1][j] - zr[i]) / zr[i] < 0.3),
                      bool(mac(prev[2][j], sh[i]) >= 0.85)]
                nst += all(st)
            rows.append(f"{n}:{fr[i]:.3f}/{zr[i]:.4f}" + ("" if st is None else "".join("+" if s else "x" for s in st)))
        prev = P[n]
    return dict(stable_orders=nst, of_orders=len(P), per_order_f_zeta_stableFZM=rows)


# ------------------------------------------------------------------ main
def main():
    dd = sys.argv[1]
    out = {"versions": f"numpy {np.__version__}, scipy {scipy.__version__}"}
    cm = read(os.path.join(dd, "f16_fullmsine_L3.csv"))
    fm, Hm, Sm = msine_frf(cm)
    cs = read(os.path.join(dd, "f16_sinesw_L3.csv"))
    cs = {k: v[:N_SWEEP] for k, v in cs.items()}
    x = cs["force"]
    L = len(x)
    X = np.fft.rfft(x)
    f = np.fft.rfftfreq(L, 1 / FS)
    H = np.array([np.fft.rfft(cs[o]) / X for o in OUT])

    # sweep law from the force's Hilbert phase
    a = hilbert(sosfiltfilt(butter(4, [1, 20], btype="band", fs=FS, output="sos"), x))
    ph = np.unwrap(np.angle(a))
    fin = np.gradient(ph) * FS / (2 * np.pi)
    t = np.arange(L) / FS
    sel = (t > 20) & (t < 250)
    rate, f0 = np.polyfit(t[sel], fin[sel], 1)
    out["sweep_law"] = dict(f0_hz=round(f0, 3), rate_hz_per_s=round(rate, 5),
                            t_at_6p55_s=round((6.55 - f0) / rate, 1), t_at_7p26_s=round((7.26 - f0) / rate, 1))

    # 1. FRFs at the mode
    r = {}
    for k, o in enumerate(OUT):
        m = (f > 6.35) & (f < 6.75)
        mm = (fm > 6.35) & (fm < 6.75)
        ref = "phase" if o == "acc_exc" else "mag"
        r[o] = dict(
            sweep_max_abs_H_6p35_6p75=[round(float(f[m][np.argmax(abs(H[k, m]))]), 3), round(float(abs(H[k, m]).max()), 4)],
            msine_max_abs_H_6p35_6p75=[round(float(fm[mm][np.argmax(abs(Hm[k, mm]))]), 3), round(float(abs(Hm[k, mm]).max()), 4)],
            sweep_phase_range_deg_6p35_6p75=round(float(np.ptp(np.unwrap(np.angle(H[k, m]))) * 180 / np.pi), 1),
            msine_phase_range_deg_6p35_6p75=round(float(np.ptp(np.unwrap(np.angle(Hm[k, mm]))) * 180 / np.pi), 1))
        # sweep vs msine at the multisine lines (sweep averaged over each multisine line's cell)
        cell = np.array([H[k, (f > fl - 0.0244) & (f <= fl + 0.0244)].mean() for fl in fm[(fm > 6.2) & (fm < 6.9)]])
        hm = Hm[k, (fm > 6.2) & (fm < 6.9)]
        r[o]["rel_rms_diff_sweep_vs_msine_6p2_6p9"] = round(float(np.sqrt(np.mean(abs(cell - hm) ** 2) / np.mean(abs(hm) ** 2))), 3)
    out["frf_at_6p5"] = r

    # 2. noise
    tool = tool_sweep(x, [cs[o] for o in OUT])
    S_d2 = d2_sigma(H)
    band = (f > 6.45) & (f < 6.65)
    Xin = np.median(abs(X[(f > 6.2) & (f < 6.9)]))
    fk, Hk, Sk = tool["f"], tool["H"], tool["S"]
    nz = {}
    for k, o in enumerate(OUT):
        Ef = np.fft.rfft(tool["resid"][k], tool["n"])
        fn = np.fft.rfftfreq(tool["n"], 1 / FS)
        bn = (fn > 6.45) & (fn < 6.65)
        Y = np.fft.rfft(cs[o])
        nz[o] = dict(
            fine_d2_sigma_6p2_6p9=float("%.3g" % np.median(S_d2[k, (f > 6.2) & (f < 6.9)])),
            fine_residual_sigma_6p45_6p65=float("%.3g" % np.sqrt(np.mean(abs(Ef[bn]) ** 2 / abs(tool["X"][bn]) ** 2))),
            out_of_band_16_20Hz_sigma=float("%.3g" % (np.sqrt(np.mean(abs(Y[(f > 16) & (f < 20)]) ** 2)) / Xin)),
            tool_grid_sigma_at_6p55=float("%.3g" % Sk[k, np.argmin(abs(fk - 6.55))]),
            tool_grid_snr_abs_H_over_sigma={str(fc): int(abs(Hk[k, j]) / Sk[k, j]) for fc in (3.44, 5.14, 6.55, 7.26, 9.11)
                                            for j in [np.argmin(abs(fk - fc))]},
            tool_grid_median_sigma={b: float("%.3g" % np.median(Sk[k, (fk > lo) & (fk < hi)]))
                                    for b, (lo, hi) in {"2-5": (2, 5), "5.5-6.3": (5.5, 6.3), "6.4-6.7": (6.4, 6.7),
                                                        "7.0-7.5": (7.0, 7.5), "8-15": (8, 15)}.items()})
    out["noise"] = dict(fine_df_hz=round(FS / L, 5), tool_K=tool["K"], tool_K_s=tool["K"] / FS,
                        tool_grid_df_hz=FS / tool["K"], tool_decay_found_s=tool["decay"] / FS, per_output=nz)

    # 3. local fits
    flat = np.ones_like(S_d2)
    fits = {}
    for name, (ff, hh, ss) in {"msine_1/sigma_period_scatter": (fm, Hm, Sm),
                               "sweep_fine_1/sigma_d2": (f, H, S_d2),
                               "sweep_fine_unit_weights": (f, H, flat),
                               "sweep_toolgrid_1/sigma_tool": (fk, Hk, Sk)}.items():
        fits[name] = [local_fit(ff, hh, ss, 6.0, 8.3, (6.55, 7.25)), local_fit(ff, hh, ss, 6.2, 6.9, (6.55,))]
    out["local_fits"] = fits

    # 4. time windows
    NF = 2**17
    tof = lambda fr: (fr - f0) / rate
    tw = {}
    bw = (f > 6.2) & (f < 6.9)
    for name, (fa, fb) in {"5.5-8.5 Hz": (8.5, 5.5), "5.5-7.5 Hz": (7.5, 5.5), "4.5-7.0 Hz (after torsion)": (7.0, 4.5),
                           "6.0-7.0 Hz (after torsion)": (7.0, 6.0)}.items():
        i0, i1 = int(tof(fa) * FS), int(tof(fb) * FS)
        w = tukey(i1 - i0, 0.3)
        fw = np.fft.rfftfreq(NF, 1 / FS)
        Xw = np.fft.rfft(x[i0:i1] * w, NF)
        d = []
        for k, o in enumerate(OUT):
            Hw = np.fft.rfft(cs[o][i0:i1] * w, NF) / Xw
            Hwi = np.interp(f[bw], fw, Hw.real) + 1j * np.interp(f[bw], fw, Hw.imag)
            d.append(round(float(np.sqrt(np.mean(abs(Hwi - H[k, bw]) ** 2) / np.mean(abs(H[k, bw]) ** 2))), 4))
        tw[f"{name}, t {tof(fa):.0f}-{tof(fb):.0f} s"] = d
    lp = butter(4, 0.3, fs=FS, output="sos")
    dem = lambda s: sosfiltfilt(lp, s * np.exp(-1j * np.angle(a)))
    Xd = dem(x)
    sel = (fin > 6.3) & (fin < 6.9)
    dm = {}
    for k, o in enumerate(OUT):
        Hd = dem(cs[o]) / Xd
        j = np.argmax(np.where(sel, abs(Hd), 0))
        dm[o] = dict(f_inst_at_peak=round(float(fin[j]), 3), abs_H=round(float(abs(Hd[j])), 4))
    out["time_windows"] = dict(rel_rms_diff_to_full_record_6p2_6p9_per_output=tw, demodulated_peak_6p3_6p9=dm)

    # 5. residual energy at 6.45-6.65 Hz by time segment
    edges = [0, 140, 150, 160, 170, 180, 200, 225, 250, L / FS]
    ws = []
    for lo, hi in zip(edges[:-1], edges[1:]):
        up = 0.5 + 0.5 * np.tanh((t - lo)) if lo > 0 else np.ones(L)
        dn = 0.5 - 0.5 * np.tanh((t - hi)) if hi < L / FS else np.ones(L)
        ws.append(up * dn)
    ws = np.array(ws) / np.sum(ws, 0)
    fn = np.fft.rfftfreq(tool["n"], 1 / FS)
    bn = (fn > 6.45) & (fn < 6.65)
    rb = {}
    for k, o in enumerate(OUT):
        e = tool["resid"][k]
        tot = np.mean(abs(np.fft.rfft(e, tool["n"])[bn]) ** 2)
        rb[o] = {f"{lo:g}-{hi:.0f} s": round(float(np.mean(abs(np.fft.rfft(e * w, tool["n"])[bn]) ** 2) / tot), 4)
                 for (lo, hi), w in zip(zip(edges[:-1], edges[1:]), ws)}
    out["residual_by_time_fraction_of_power_6p45_6p65"] = rb

    # 6. LSCF stabilisation at 6.55 Hz on ident's-grid FRF, 2-15 Hz
    m = (fk >= 2) & (fk <= 15)
    ff, hh, ss = fk[m], Hk[:, m], Sk[:, m]
    sflat = np.median(ss, axis=1, keepdims=True) * np.ones_like(ss)
    out["lscf_6p5"] = {
        "tool_sigma_orders_2_40": track(lscf(ff, hh, abs(hh) / ss, range(2, 41, 2)), 6.55),
        "tool_sigma_orders_2_60": track(lscf(ff, hh, abs(hh) / ss, range(2, 61, 2)), 6.55),
        "flat_sigma_per_output_orders_2_40": track(lscf(ff, hh, abs(hh) / sflat, range(2, 41, 2)), 6.55),
        "torsion_7p24_tool_sigma_orders_2_40": {k: v for k, v in track(lscf(ff, hh, abs(hh) / ss, range(2, 41, 2)), 7.24).items()
                                                if k != "per_order_f_zeta_stableFZM"},
        "msine_orders_2_40": track(lscf(fm, Hm, abs(Hm) / Sm, range(2, 41, 2)), 6.55),
    }
    json.dump(out, sys.stdout, indent=1)
    print()


if __name__ == "__main__":
    main()
