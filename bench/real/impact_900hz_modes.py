"""How many modes are near 900 Hz in the measured hammer hits (impact_hits_1-3.csv), and what is
their damping? Independent numpy/scipy cross-check of the envelope reference
(bench/real/impact_envelope.py) and of a pole-residue fit of the exponentially windowed H1.

Data: three hits, 25.6 kHz, 1 s each, hit h = rows h*25600 .. (h+1)*25600, columns time_s,force,acc.

Checks (all printed as one JSON document):
  record_end    the 900 Hz response at the end of each 1 s record against the noise floor, so the
                unwindowed DFT of the full record is a clean FRF (no truncation leakage worth naming).
  h1_peaks      H1 = mean(conj(F) A) / mean(|F|^2) over the hits, no window, 4x zero-padded
                (0.25 Hz grid): local maxima of |H1| and phase extrema in 850-950 Hz.
  frf_fits      local rational-fraction fits of the unpadded (1 Hz) H1 in 875-930 Hz:
                sum of n modes R/(s-lam) + conj, plus a complex constant and a complex slope,
                n = 1, 2, 3; weighted least squares (scipy.optimize.least_squares) with unit
                weights and with relative weights 1/|H1|; also per hit (n = 1, 2).
  time_domain   each hit's response complex-demodulated at 900 Hz, low-passed (+-60 Hz, zero
                phase), decimated to 800 Hz, then ESPRIT with 1..4 damped exponentials on the free
                decay 0.03-0.6 s, amplitudes by linear least squares.  The beating period and the
                depth of the envelope modulation follow from the 2nd (906 Hz) component.
  zeta_vs_time  damping of the dominant mode in successive time windows (906 Hz and 851 Hz
                components, fitted over 0.03-0.6 s, subtracted first): does it stay constant?
                The 2640 Hz mode is treated the same way as a control.
  envelope      the reference method (+-3 % Butterworth band, sosfiltfilt, log Hilbert envelope
                line fit over 0.05-0.8 s) on the data, over a shorter span, and on a synthetic
                signal built from the linear 3-exponential time-domain fit plus white noise of the
                measured level (known damping): this separates method bias from data behaviour.
  exp_window    exp(-t/tau) on force and response, H1, 1- and 2-mode fits, window damping removed
                (zeta = zeta_fit - 1/(tau*omega)).

Usage: python3 impact_900hz_modes.py DATA_DIR   (numpy, scipy; single process, ~10-20 s)
"""
import json
import sys

import numpy as np
import scipy
from scipy.optimize import least_squares
from scipy.signal import butter, find_peaks, hilbert, sosfiltfilt

FS = 25600
N = FS  # samples per hit
T = np.arange(N) / FS
DEC = 32  # 25.6 kHz -> 800 Hz after demodulation
FSD = FS / DEC
FIT_BAND = (875.0, 930.0)


def load(data_dir):
    d = np.loadtxt(f"{data_dir}/impact_hits_1-3.csv", delimiter=",", skiprows=1)
    f = np.array([d[h * N:(h + 1) * N, 1] for h in range(3)])
    a = np.array([d[h * N:(h + 1) * N, 2] for h in range(3)])
    return f, a


# ---------------------------------------------------------------- frequency domain
def spectra(f, a, pad=1, win=None):
    if win is not None:
        f, a = f * win, a * win
    n = N * pad
    ff, af = np.fft.rfft(f, n, axis=1), np.fft.rfft(a, n, axis=1)
    fr = np.fft.rfftfreq(n, 1 / FS)
    sfa, sff, saa = np.mean(np.conj(ff) * af, 0), np.mean(abs(ff) ** 2, 0), np.mean(abs(af) ** 2, 0)
    return fr, sfa / sff, abs(sfa) ** 2 / (sff * saa), af / ff


def rf_model(p, w, nm):
    s = 1j * w
    h = np.zeros(len(w), complex)
    for k in range(nm):
        fk, z, rr, ri = p[4 * k:4 * k + 4]
        wn = 2 * np.pi * fk
        lam = -z * wn + 1j * wn * np.sqrt(1 - z * z)
        r = (rr + 1j * ri) * 1e3
        h += r / (s - lam) + np.conj(r) / (s - np.conj(lam))
    x = (w - 2 * np.pi * 900) / (2 * np.pi * 50)
    c = p[4 * nm:]
    return h + (c[0] + 1j * c[1]) + (c[2] + 1j * c[3]) * x


def rf_fit(fr, h, sig, band, inits):
    m = (fr >= band[0]) & (fr <= band[1])
    w, hm, s = 2 * np.pi * fr[m], h[m], sig[m]
    nm = len(inits)
    p0, lb, ub = [], [], []
    for fk, z in inits:
        r = hm[np.argmin(abs(fr[m] - fk))] * z * 2 * np.pi * fk / 1e3
        p0 += [fk, z, r.real, r.imag]
        lb += [fk - 15, 1e-5, -np.inf, -np.inf]
        ub += [fk + 15, 0.05, np.inf, np.inf]
    p0 += [0.0] * 4
    lb += [-np.inf] * 4
    ub += [np.inf] * 4

    def res(p):
        r = (rf_model(p, w, nm) - hm) / s
        return np.concatenate([r.real, r.imag])

    r = least_squares(res, p0, bounds=(lb, ub), x_scale="jac", max_nfev=20000)
    chi2 = float(np.sum(r.fun ** 2))
    dof = len(r.fun) - len(r.x)
    try:
        se = np.sqrt(np.diag(np.linalg.inv(r.jac.T @ r.jac)) * chi2 / dof)
    except np.linalg.LinAlgError:
        se = np.full(len(r.x), np.nan)
    modes = []
    for k in range(nm):
        modes.append({"f_hz": round(float(r.x[4 * k]), 3), "zeta": round(float(r.x[4 * k + 1]), 6),
                      "zeta_se": float(f"{se[4 * k + 1]:.2g}"),
                      "abs_residue": round(float(abs(r.x[4 * k + 2] + 1j * r.x[4 * k + 3]) * 1e3), 1)})
    return {"n_modes": nm, "chi2_per_dof": float(f"{chi2 / dof:.4g}"), "modes": modes}, r.x


def peaks_850_950(fr, h):
    """Maxima of |H| (prominence > 2 % of the band maximum) and phase extrema (prominence > 3 deg)."""
    m = (fr >= 850) & (fr <= 950)
    fm, mag, ph = fr[m], abs(h[m]), np.degrees(np.unwrap(np.angle(h[m])))
    pk = find_peaks(mag, prominence=0.02 * mag.max())[0]
    mi = find_peaks(-mag, prominence=0.02 * mag.max())[0]
    pmax = find_peaks(ph, prominence=3.0)[0]
    pmin = find_peaks(-ph, prominence=3.0)[0]
    return {"mag_maxima": [[float(fm[k]), round(float(mag[k]), 1)] for k in pk],
            "mag_minima": [[float(fm[k]), round(float(mag[k]), 1)] for k in mi],
            "phase_maxima_deg": [[float(fm[k]), round(float(ph[k]), 1)] for k in pmax],
            "phase_minima_deg": [[float(fm[k]), round(float(ph[k]), 1)] for k in pmin]}


# ---------------------------------------------------------------- time domain
def demod(y, fc, bw=60.0):
    z = y * np.exp(-2j * np.pi * fc * T)
    sos = butter(6, bw, fs=FS, output="sos")
    z = sosfiltfilt(sos, z.real) + 1j * sosfiltfilt(sos, z.imag)
    return z[::DEC], T[::DEC]


def esprit(x, tt, p):
    """Complex damped exponentials x(t) ~ sum a_k exp(lam_k t) (t absolute)."""
    n = len(x)
    l = n // 2
    hank = np.array([x[i:i + l] for i in range(n - l + 1)]).T
    u = np.linalg.svd(hank, full_matrices=False)[0][:, :p]
    lam = np.log(np.linalg.eigvals(np.linalg.lstsq(u[:-1], u[1:], rcond=None)[0])) * FSD
    v = np.exp(np.outer(tt, lam))
    amp = np.linalg.lstsq(v, x, rcond=None)[0]
    return lam, amp, float(np.linalg.norm(x - v @ amp) / np.linalg.norm(x))


def describe(lam, amp, fc, t_ref):
    out = []
    for k in np.argsort(-abs(amp * np.exp(lam * t_ref))):
        fk = fc + lam[k].imag / (2 * np.pi)
        out.append({"f_hz": round(float(fk), 3), "zeta": round(float(-lam[k].real / (2 * np.pi * fk)), 6),
                    "amp_at_t_ref": round(float(abs(amp[k] * np.exp(lam[k] * t_ref))) * 2, 3)})
    return out


def single_exp(x, tt, lam0, amp0):
    t0 = tt[0]

    def res(p):
        r = (p[2] + 1j * p[3]) * np.exp((-p[1] + 2j * np.pi * p[0]) * (tt - t0)) - x
        return np.concatenate([r.real, r.imag])

    c = amp0 * np.exp(lam0 * t0)
    return least_squares(res, [lam0.imag / (2 * np.pi), -lam0.real, c.real, c.imag], x_scale="jac").x


def zeta_vs_time(a, fc, p_global, windows):
    rows = []
    for h in range(3):
        zd, td = demod(a[h], fc)
        m = (td >= 0.03) & (td <= 0.6)
        lam, amp, _ = esprit(zd[m], td[m], p_global)
        k = int(np.argmin(abs(lam.imag)))
        row = []
        for w0, w1 in windows:
            mm = (td >= w0) & (td <= w1)
            x = zd[mm].copy()
            for i in range(len(lam)):
                if i != k:
                    x -= amp[i] * np.exp(lam[i] * td[mm])
            p = single_exp(x, td[mm], lam[k], amp[k])
            row.append(round(float(p[1] / (2 * np.pi * (fc + p[0]))), 6))
        rows.append(row)
    return rows


# ---------------------------------------------------------------- reference envelope method
def envelope_zeta(y, f0, t0=0.05, t1=0.8, rel_bw=0.03):
    sos = butter(4, [f0 * (1 - rel_bw), f0 * (1 + rel_bw)], btype="band", fs=FS, output="sos")
    e = np.abs(hilbert(sosfiltfilt(sos, y)))
    m = (T > t0) & (T < t1)
    return float(-np.polyfit(T[m], np.log(e[m]), 1)[0] / (2 * np.pi * f0))


def noise_sigma(a):
    """White-noise std of the response, from a mode-free band (1000 +- 20 Hz) late in the record."""
    s = []
    for h in range(3):
        z, td = demod(a[h], 1000.0, bw=20.0)
        m = td > 0.7
        s.append(np.sqrt(np.mean(abs(z[m]) ** 2) * FS / (2 * 20.0)))
    return float(np.mean(s))


def main(data_dir):
    f, a = load(data_dir)
    out = {"source": f"numpy {np.__version__}, scipy {scipy.__version__}"}

    # 1. record end vs noise floor, at 900 Hz
    sig_n = noise_sigma(a)
    rec = []
    for h in range(3):
        z, td = demod(a[h], 900.0, bw=20.0)
        zn, _ = demod(a[h], 1000.0, bw=20.0)
        first = np.sqrt(np.mean(abs(z[(td > 0.01) & (td < 0.06)]) ** 2))
        last = np.sqrt(np.mean(abs(z[td > 0.95]) ** 2))
        noise = np.sqrt(np.mean(abs(zn[td > 0.7]) ** 2))
        rec.append({"hit": h, "band900_last50ms_vs_first_dB": round(20 * np.log10(last / first), 1),
                    "band900_last50ms_vs_noise_dB": round(20 * np.log10(last / noise), 1)})
    out["record_end"] = {"noise_sigma_broadband": float(f"{sig_n:.3g}"), "per_hit": rec}

    # 2. H1 without window
    fr4, h4, coh4, _ = spectra(f, a, pad=4)
    out["h1_peaks"] = peaks_850_950(fr4, h4)
    out["h1_peaks"]["min_coherence_880_930"] = round(float(coh4[(fr4 > 880) & (fr4 < 930)].min()), 5)

    fr, h1, coh, hh = spectra(f, a, pad=1)
    inits = [[(900.2, 0.0015)], [(900.2, 0.0015), (906.3, 0.003)],
             [(900.2, 0.0015), (906.3, 0.003), (899.3, 0.005)]]
    fits = {}
    for wname, sig in (("unit", np.ones_like(fr)), ("relative_1/|H|", abs(h1))):
        fits[wname] = [rf_fit(fr, h1, sig, FIT_BAND, i)[0] for i in inits]
    per_hit = []
    for h in range(3):
        e = {"hit": h}
        for wname, sig in (("unit", np.ones_like(fr)), ("relative", abs(hh[h]))):
            r1 = rf_fit(fr, hh[h], sig, FIT_BAND, inits[0])[0]
            r2 = rf_fit(fr, hh[h], sig, FIT_BAND, inits[1])[0]
            e[wname] = {"1mode_zeta": r1["modes"][0]["zeta"], "2mode": r2["modes"],
                        "chi2_ratio_1over2": round(r1["chi2_per_dof"] / r2["chi2_per_dof"], 1)}
        per_hit.append(e)
    out["frf_fits"] = {"band_hz": FIT_BAND, "h1_mean_of_hits": fits, "per_hit": per_hit}

    # 3. time domain: ESPRIT on the demodulated free decay
    td_out, beats = [], []
    for h in range(3):
        zd, td = demod(a[h], 900.0)
        m = (td >= 0.03) & (td <= 0.6)
        e = {"hit": h}
        for p in (1, 2, 3, 4):
            lam, amp, rr = esprit(zd[m], td[m], p)
            e[f"p{p}"] = {"rel_residual": round(rr, 4), "components": describe(lam, amp, 900.0, 0.03)}
            if p == 3:
                c = e["p3"]["components"]
                main, sec = c[0], [x for x in c if 902 < x["f_hz"] < 912]
                if sec:
                    sec = sec[0]
                    beats.append({"hit": h, "f2_minus_f1_hz": round(sec["f_hz"] - main["f_hz"], 2),
                                  "beat_period_s": round(1 / (sec["f_hz"] - main["f_hz"]), 3),
                                  "amp_ratio_at_0.03s": round(sec["amp_at_t_ref"] / main["amp_at_t_ref"], 3)})
        td_out.append(e)
    out["time_domain"] = {"span_s": [0.03, 0.6], "per_hit": td_out, "beating": beats}

    windows = [(0.01, 0.1), (0.05, 0.15), (0.1, 0.2), (0.15, 0.25), (0.2, 0.3), (0.3, 0.4),
               (0.4, 0.5), (0.5, 0.6), (0.6, 0.7), (0.7, 0.8)]
    out["zeta_vs_time"] = {"windows_s": windows,
                           "900Hz_per_hit": zeta_vs_time(a, 900.0, 3, windows),
                           "2640Hz_per_hit_control": zeta_vs_time(a, 2640.26, 1, windows)}

    # 4. reference envelope method: data, short span, synthetic with known damping
    rng = np.random.default_rng(0)
    env = []
    for h in range(3):
        zd, td = demod(a[h], 900.0)
        m = (td >= 0.03) & (td <= 0.6)
        lam, amp, _ = esprit(zd[m], td[m], 3)
        k = int(np.argmin(abs(lam.imag)))
        t_hit = np.argmax(f[h]) / FS
        zs = np.exp(np.outer(T, lam)) @ amp
        ys = 2 * np.real(zs * np.exp(2j * np.pi * 900.0 * T)) * (T >= t_hit)
        ys = ys + rng.normal(0, sig_n, N)
        env.append({"hit": h,
                    "data_0.05-0.8": round(envelope_zeta(a[h], 900.4), 6),
                    "data_0.05-0.4": round(envelope_zeta(a[h], 900.4, 0.05, 0.4), 6),
                    "data_0.4-0.8": round(envelope_zeta(a[h], 900.4, 0.4, 0.8), 6),
                    "synthetic_true_main_zeta": round(float(-lam[k].real / (2 * np.pi * (900 + lam[k].imag / (2 * np.pi)))), 6),
                    "synthetic_envelope_0.05-0.8": round(envelope_zeta(ys, 900.4), 6)})
    out["envelope"] = env

    # 5. exponential window
    ew = []
    for tau in (0.5, 0.25, 0.1):
        frw, hw, _, _ = spectra(f, a, pad=1, win=np.exp(-T / tau))
        e = {"tau_s": tau}
        for wname, sig in (("unit", np.ones_like(frw)), ("relative", abs(hw))):
            for nm in (1, 2):
                r = rf_fit(frw, hw, sig, FIT_BAND, inits[nm - 1])[0]
                m0 = r["modes"][0]
                e[f"{wname}_{nm}mode_zeta_corrected"] = round(m0["zeta"] - 1 / (tau * 2 * np.pi * m0["f_hz"]), 6)
        ew.append(e)
    out["exp_window"] = ew

    td3 = [e["p3"]["components"][0]["zeta"] for e in td_out]
    out["summary_900Hz_main_mode_zeta"] = {
        "time_domain_esprit_3exp_0.03-0.6s": [min(td3), max(td3)],
        "frf_2mode_unit_relative": [fits["unit"][1]["modes"][0]["zeta"], fits["relative_1/|H|"][1]["modes"][0]["zeta"]],
        "frf_3mode_unit_relative": [fits["unit"][2]["modes"][0]["zeta"], fits["relative_1/|H|"][2]["modes"][0]["zeta"]],
        "frf_1mode_relative_(biased)": fits["relative_1/|H|"][0]["modes"][0]["zeta"],
        "envelope_0.05-0.4s": [min(e["data_0.05-0.4"] for e in env), max(e["data_0.05-0.4"] for e in env)],
        "envelope_0.4-0.8s": [min(e["data_0.4-0.8"] for e in env), max(e["data_0.4-0.8"] for e in env)],
        "envelope_bias_on_linear_synthetic": round(float(np.mean([e["synthetic_envelope_0.05-0.8"] / e["synthetic_true_main_zeta"] - 1 for e in env])), 4)}

    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main(sys.argv[1])
