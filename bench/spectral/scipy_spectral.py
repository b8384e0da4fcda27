"""The dsp spectral benchmark done the way a scipy user would do it.

One input and three outputs, 6 M samples each at 10 kHz, loaded from the .npy files written by
`cargo run --release -p dsp --example write_bench_data -- DIR` (the same data the Rust benchmark
generates in memory). nperseg 8192, Hann, 50 % overlap: Pxx = welch(x); per output
Pyy = welch(y), Pxy = csd(x, y), Cxy = coherence(x, y), H1 = Pxy / Pxx, H2 = Pyy / conj(Pxy).
Prints one JSON line with the median time of several repetitions.

Usage: python3 scipy_spectral.py DIR [REPS]
"""
import json
import os
import sys
import time

import numpy as np
import scipy
import scipy.signal as sig


def job(x, ys, fs):
    kw = dict(fs=fs, window="hann", nperseg=8192, noverlap=4096)
    _, pxx = sig.welch(x, **kw)
    out = []
    for y in ys:
        _, pyy = sig.welch(y, **kw)
        _, pxy = sig.csd(x, y, **kw)
        _, cxy = sig.coherence(x, y, **kw)
        out.append((pxy / pxx, pyy / np.conj(pxy), cxy))
    return out


def main():
    d = sys.argv[1]
    reps = int(sys.argv[2]) if len(sys.argv) > 2 else 3
    x = np.load(os.path.join(d, "x.npy"))
    ys = [np.load(os.path.join(d, f"y{i}.npy")) for i in (1, 2, 3)]
    times = []
    for _ in range(reps):
        t = time.perf_counter()
        job(x, ys, 10_000.0)
        times.append(time.perf_counter() - t)
    print(json.dumps({
        "bench": "scipy-spectral", "n_samples": int(x.size), "reps": reps,
        "scipy_s": sorted(times)[len(times) // 2], "scipy_version": scipy.__version__,
        "numpy_version": np.__version__, "cores": os.cpu_count(),
    }))


if __name__ == "__main__":
    main()
