#!/usr/bin/env python3
"""1σ calibration of `ident run` at pipeline level (issue #5).

Simulates the three-mass spec (its FRF runs only) under N seeds, runs `ident run` on each, and
counts how often the reported 1σ of each stiffness correction and damping ratio holds

- the truth of the spec (truth.toml), and
- the noise-free answer: the same spec simulated at 150 dB SNR and analysed by the same pipeline.

The two differ by what the model cannot describe. The truth couples every wire's violin modes
into its stiffness, k(ω) = k·(1 + ε Σₙ 2iζₙωₙω / (ωₙ² − ω² + 2iζₙωₙω)) (docs/physics.md, "Strings and violin modes"). Below
ωₙ that term is an extra loss i·ω·(2kεζₙ/ωₙ), a viscous damper, which a chain without violin
coupling would count in its damping ratios; `ident run` refits with the detected violin modes'
coupling in the model, so the damping ratios are judged against the truth's. A calibrated
Gaussian estimate gives 68 %; the acceptance band is 60–80 %.

It also counts, for the measured modes (`measured_modes`, matched to the truth's modes within
2 % in frequency) and the violin modes (`violin`, matched by link and order), how often the
reported f ± σ, ζ ± σ and the wires' ε ± σ hold the truth.

    cargo build --release
    python3 bench/fit/calibrate.py [--ident target/release/ident] [--seeds 50]

`--mass-std 0.02` declares every body's mass to ±2 % and draws the truth's masses from that
spread per seed (a truth the model does not contain exactly: the fit holds the nominal masses
and adds their effect to each σ as its systematic part).

`--skew-std 2e-8` declares every output channel's timing to ±20 ns relative to the input and
draws the truth's skews from that spread per seed (a delay the fit holds at zero, adding its
spread to each σ as a systematic part).

`--spec two-mass --violin 6,0.6,0.002` studies another fixture's spec with a truth whose wires
carry more violin orders, some of them above the analysed band (the model-form case of the
calibration issue): every order below and above the band adds a loss the refit must hold.

The same check is the ignored test `three_mass_one_sigma_is_calibrated_over_50_seeds` in
tests/run.rs.
"""
import argparse, json, pathlib, re, subprocess, tempfile, tomllib

root = pathlib.Path(__file__).resolve().parents[2]
ap = argparse.ArgumentParser()
ap.add_argument("--ident", default=str(root / "target/release/ident"))
ap.add_argument("--seeds", type=int, default=50)
ap.add_argument("--periods", type=int, help="periods of every chirp run")
ap.add_argument("--verbose", action="store_true", help="print every pull")
ap.add_argument("--low-only", action="store_true", help="only the chirp-low run")
ap.add_argument("--low-band-top", type=float, help="upper edge of chirp-low, Hz")
ap.add_argument("--high-band-bottom", type=float, help="lower edge of chirp-high, Hz")
ap.add_argument("--no-violin", action="store_true",
                help="drop [truth.violin]: a truth the chain model describes exactly")
ap.add_argument("--spec", default="three-mass", help="fixtures/specs/NAME.toml (default three-mass)")
ap.add_argument("--runs", help="comma-separated runs to keep (default: every periodic-chirp run)")
ap.add_argument("--violin", help="ORDERS,COUPLING,ZETA: the truth's [truth.violin] replaced")
ap.add_argument("--violin-draw", metavar="ORDERS_MAX,SPREAD",
                help="draw each wire's violin series per seed: its number of orders uniformly from "
                     "the spec's orders to ORDERS_MAX, each order's ζ log-normally with σ(ln ζ) = "
                     "SPREAD ([truth.violin] orders_max, damping_ratio_spread)")
ap.add_argument("--skew-std", type=float, metavar="SECONDS",
                help="every output channel's sampling instant known to ±SECONDS relative to the "
                     "input (skew_std_s in the manifest), the truth's skews drawn from that spread "
                     "per seed (truth.draw_skews)")
ap.add_argument("--mass-std", type=float, metavar="REL",
                help="every body's mass known to ±REL (mass_std_kg in the manifest), the truth's "
                     "masses drawn from that spread per seed (truth.draw_masses)")
args = ap.parse_args()
text = (root / f"fixtures/specs/{args.spec}.toml").read_text()
header, *blocks = text.split("[[run]]\n")
keep = args.runs.split(",") if args.runs else None
if args.low_only:
    keep = ["chirp-low"]
def run_name(block):
    return re.search(r'^name = "([^"]+)"', block, re.M).group(1)
blocks = [b for b in blocks if (run_name(b) in keep if keep else 'kind = "periodic-chirp"' in b)]
if args.violin:
    orders, coupling, zeta = args.violin.split(",")
    header = re.sub(r"(\[truth\.violin\]\n)(?:[a-z_]+ = [^\n]+\n)+",
                    f"\\g<1>coupling = {coupling}\ndamping_ratio = {zeta}\norders = {orders}\n", header)
if args.violin_draw:
    most, spread = args.violin_draw.split(",")
    header = header.replace("[truth.violin]\n",
                            f"[truth.violin]\norders_max = {most}\ndamping_ratio_spread = {spread}\n")
spec = header + "".join("[[run]]\n" + b for b in blocks)
if args.periods:
    spec = re.sub(r"periods = \d+", f"periods = {args.periods}", spec)
if args.low_band_top:
    spec = spec.replace("band_hz = [5.0, 400.0]", f"band_hz = [5.0, {args.low_band_top}]")
if args.high_band_bottom:
    spec = spec.replace("band_hz = [650.0, 2000.0]", f"band_hz = [{args.high_band_bottom}, 2000.0]")
if args.mass_std:
    spec = re.sub(r"^mass_kg = ([0-9.eE+-]+)$",
                  lambda m: f"{m.group(0)}\nmass_std_kg = {args.mass_std * float(m.group(1)):.6g}",
                  spec, flags=re.M)
    spec = spec.replace("[truth]\n", "[truth]\ndraw_masses = true\n", 1)
if args.skew_std:
    spec = spec.replace('role = "output"\n', f'role = "output"\nskew_std_s = {args.skew_std:g}\n')
    spec = spec.replace("[truth]\n", "[truth]\ndraw_skews = true\n", 1)
if args.no_violin:
    a = spec.index("[truth.violin]")
    spec = spec[:a] + spec[spec.index("[sensor]"):]
truth = tomllib.loads((root / f"fixtures/{args.spec}/truth.toml").read_text())
KEYS = [("correction", "correction_std", "stiffness_factor"), ("zeta_fit", "zeta_fit_std", "damping_ratio")]


def analyse(tmp, name, text):
    s = tmp / f"{name}.toml"
    s.write_text(text)
    exp = tmp / name
    subprocess.run([args.ident, "simulate", str(s), "--out", str(exp)], check=True, capture_output=True)
    subprocess.run([args.ident, "run", str(exp), "--quiet"], check=True, capture_output=True)
    summ = json.loads((exp / "report/summary.json").read_text())
    exp_truth = tomllib.loads((exp / "truth.toml").read_text())
    subprocess.run(["rm", "-rf", str(exp)], check=True)
    return summ, exp_truth


def modal_values(summ, exp_truth):
    """{(name, key): (value, std, truth)} for the measured modes (matched to the truth's modes
    within 2 % in frequency) and the violin modes (matched by link and order)."""
    out = {}
    for m in exp_truth.get("mode", []):
        near = [g for g in summ["measured_modes"] if abs(g["f_hz"] / m["f_hz"] - 1) <= 0.02]
        if near:
            g = min(near, key=lambda g: abs(g["f_hz"] - m["f_hz"]))
            out[(f"mode {m['index']}", "mode f")] = (g["f_hz"], g["f_std_hz"], m["f_hz"])
            out[(f"mode {m['index']}", "mode ζ")] = (g["zeta"], g["zeta_std"], m["zeta"])
    for p in (summ.get("fit") or {}).get("params", []):
        if p["name"].endswith(".mass") and p.get("value") is not None and p.get("std"):
            out[(p["name"], "mass")] = (p["value"], p["std"], exp_truth["params"][p["name"]])
    for v in exp_truth.get("violin", []):
        for g in summ["violin"]:
            if g.get("link") == v["link"] and g.get("order") == v["order"] and g.get("f_meas_hz"):
                name = f"violin {v['link']} #{v['order']}"
                for key, val, std, tv in [("violin f", "f_meas_hz", "f_meas_std_hz", "f_hz"),
                                          ("violin ζ", "zeta_meas", "zeta_meas_std", "damping_ratio"),
                                          ("violin ε", "coupling", "coupling_std", "coupling")]:
                    if g.get(val) is not None and g.get(std) is not None:
                        # One coupling per wire, shared by its orders.
                        who = f"violin {v['link']}" if key == "violin ε" else name
                        out[(who, key)] = (g[val], g[std], v[tv])
    return out


rows = []  # (name, key, value, std, truth, noise-free)
modal = []  # the same for the measured and violin modes, and the fitted masses
codes = {}  # warning code: how many over the seeds
with tempfile.TemporaryDirectory() as tmp:
    tmp = pathlib.Path(tmp)
    clean_summ, clean_truth = analyse(tmp, "clean", spec.replace("snr_db = 40.0", "snr_db = 150.0"))
    clean = {l["name"]: l for l in clean_summ["links"]}
    clean_modal = modal_values(clean_summ, clean_truth)
    for i in range(args.seeds):
        summ, exp_truth = analyse(tmp, f"e{i}", re.sub(r"^seed = \d+", f"seed = {7000 + i}", spec, flags=re.M))
        got = {l["name"]: l for l in summ["links"]}
        for link in truth["link"]:
            g = got[link["name"]]
            for key, std, tkey in KEYS:
                if g[key] is None or g[std] is None:
                    print(f"seed {7000 + i}: {link['name']} {key} not identified")
                    continue
                rows.append((link["name"], key, g[key], g[std], link[tkey], clean[link["name"]][key],
                             g.get(std + "_systematic")))
        for w in summ.get("warnings", []):
            codes[w["code"]] = codes.get(w["code"], 0) + 1
        for (name, key), (v, s, tv) in modal_values(summ, exp_truth).items():
            c = clean_modal.get((name, key), (float("nan"),))[0]
            modal.append((name, key, v, s, tv, c))

for ref, col in [("truth", 4), ("noise-free answer", 5)]:
    for key, _, _ in KEYS:
        sel = [r for r in rows if r[1] == key and r[col] is not None]
        if not sel:
            print(f"{key} against the {ref}: no value")
            continue
        inside = sum(abs(r[2] - r[col]) <= r[3] for r in sel)
        print(f"{key} against the {ref}: within 1σ in {inside}/{len(sel)} = {inside / len(sel):.3f}")
        with_sys = [r for r in sel if r[6] is not None]
        if ref == "truth" and with_sys:
            # The random part alone, √(σ² − σ_sys²): what σ would be without the held masses.
            rand = sum(abs(r[2] - r[4]) <= (max(r[3] ** 2 - r[6] ** 2, 0.0)) ** 0.5 for r in with_sys)
            share = sum(r[6] / r[3] for r in with_sys) / len(with_sys)
            print(f"  with the random part of σ only: {rand}/{len(with_sys)} = {rand / len(with_sys):.3f}"
                  f" (systematic part {share:.0%} of σ on average)")
for name in sorted({r[0] for r in rows}):
    for key, _, _ in KEYS:
        sel = [r for r in rows if r[0] == name and r[1] == key]
        t, c = sel[0][4], sel[0][5]
        if c is None:
            c = float("nan")
        print(f"  {name} {key}: truth {t:.6g}, noise-free {c:.7g} ({(c - t) / t:+.3%})")
        for ref, col in [("truth", 4), ("noise-free", 5)]:
            v = [(r[2] - r[col]) / r[3] for r in sel if r[col] is not None]
            if len(v) < 2:
                continue
            m = sum(v) / len(v)
            sd = (sum((x - m) ** 2 for x in v) / (len(v) - 1)) ** 0.5
            print(f"    pull against the {ref}: mean {m:+.2f}, std {sd:.2f}")
            if args.verbose:
                print("      " + " ".join(f"{x:+.1f}" for x in sorted(v)))
        vals = [r[2] for r in sel]
        sds = [r[3] for r in sel]
        mv = sum(vals) / len(vals)
        emp = (sum((x - mv) ** 2 for x in vals) / (len(vals) - 1)) ** 0.5
        rms = (sum(x * x for x in sds) / len(sds)) ** 0.5
        print(f"    scatter of the estimates {emp:.3g}, rms reported σ {rms:.3g} "
              f"(ratio {emp / rms:.2f}), reported σ from {min(sds):.3g} to {max(sds):.3g}")

print("warnings over the seeds: " + ", ".join(f"{c} {n}" for c, n in sorted(codes.items())))
print("measured and violin modes, fitted masses (each matched to the truth; found in how many seeds):")
for key in ["mode f", "mode ζ", "violin f", "violin ζ", "violin ε", "mass"]:
    sel = [r for r in modal if r[1] == key and r[3] and r[3] > 0]
    if not sel:
        continue
    inside = sum(abs(r[2] - r[4]) <= r[3] for r in sel)
    print(f"{key} against the truth: within 1σ in {inside}/{len(sel)} = {inside / len(sel):.3f}")
    for name in sorted({r[0] for r in sel}):
        one = [r for r in sel if r[0] == name]
        v = [(r[2] - r[4]) / r[3] for r in one]
        m = sum(v) / len(v)
        sd = (sum((x - m) ** 2 for x in v) / max(len(v) - 1, 1)) ** 0.5
        ins = sum(abs(x) <= 1 for x in v)
        print(f"  {name}: {ins}/{len(one)} within 1σ, pull mean {m:+.2f}, std {sd:.2f}, "
              f"truth {one[0][4]:.6g}, noise-free {one[0][5]:.7g}")
