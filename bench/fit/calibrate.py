#!/usr/bin/env python3
"""1σ calibration of `ident run` at pipeline level (issue #5).

Simulates the three-mass spec (its FRF runs only) under N seeds, runs `ident run` on each, and
counts how often the truth lies within the reported 1σ of each stiffness correction and damping
ratio. A calibrated Gaussian estimate gives 68 %; the acceptance band is 60–80 %.

    cargo build --release
    python3 bench/fit/calibrate.py [--ident target/release/ident] [--seeds 50]

The same check is the ignored test `three_mass_one_sigma_is_calibrated_over_50_seeds` in
tests/run.rs.
"""
import argparse, json, pathlib, subprocess, tempfile, tomllib

root = pathlib.Path(__file__).resolve().parents[2]
ap = argparse.ArgumentParser()
ap.add_argument("--ident", default=str(root / "target/release/ident"))
ap.add_argument("--seeds", type=int, default=50)
args = ap.parse_args()
spec = (root / "fixtures/specs/three-mass.toml").read_text()
spec = spec[: spec.index('[[run]]\nname = "sweep"')]
truth = tomllib.loads((root / "fixtures/three-mass/truth.toml").read_text())
counts = {"correction": [0, 0], "zeta": [0, 0]}
pulls = []
with tempfile.TemporaryDirectory() as tmp:
    tmp = pathlib.Path(tmp)
    for i in range(args.seeds):
        s = tmp / f"s{i}.toml"
        s.write_text(spec.replace("seed = 1996", f"seed = {7000 + i}"))
        exp = tmp / f"e{i}"
        subprocess.run([args.ident, "simulate", str(s), "--out", str(exp)], check=True, capture_output=True)
        subprocess.run([args.ident, "run", str(exp), "--quiet"], check=True, capture_output=True)
        summ = json.loads((exp / "report/summary.json").read_text())
        for link in truth["link"]:
            got = next(l for l in summ["links"] if l["name"] == link["name"])
            for key, std, want in [
                ("correction", "correction_std", link["stiffness_factor"]),
                ("zeta_fit", "zeta_fit_std", link["damping_ratio"]),
            ]:
                c = counts["correction" if key == "correction" else "zeta"]
                pull = (got[key] - want) / got[std]
                c[0] += abs(pull) <= 1.0
                c[1] += 1
                pulls.append((link["name"], key, pull))
        subprocess.run(["rm", "-rf", str(exp)], check=True)
for k, (inside, total) in counts.items():
    print(f"{k}: truth within 1σ in {inside}/{total} = {inside / total:.3f}")
for name in sorted({p[0] for p in pulls}):
    for key in ("correction", "zeta_fit"):
        v = [p[2] for p in pulls if p[0] == name and p[1] == key]
        m = sum(v) / len(v)
        sd = (sum((x - m) ** 2 for x in v) / (len(v) - 1)) ** 0.5
        print(f"  {name} {key}: mean pull {m:+.2f}, pull std {sd:.2f}")
