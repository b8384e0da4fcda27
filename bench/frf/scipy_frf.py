"""The whole `ident frf` job done the way a scipy user would do it, as one process.

Loads the four channels from the .npy files written by
`cargo run --release -p dsp --example write_bench_data -- DIR` (the same samples that
`examples/write_bench_recording.rs` writes into MCAP), computes H1, H2 and coherence for the three
outputs with scipy.signal (nperseg 8192, Hann, 50 % overlap), and saves them to an .npz file.
The caller times the whole process (interpreter start, imports, loading, computing, writing).

Usage: python3 scipy_frf.py NPY_DIR OUT.npz
"""
import os
import sys

import numpy as np
import scipy.signal as sig


def main():
    d, out = sys.argv[1], sys.argv[2]
    fs = 10_000.0
    kw = dict(fs=fs, window="hann", nperseg=8192, noverlap=4096)
    x = np.load(os.path.join(d, "x.npy"))
    f, pxx = sig.welch(x, **kw)
    result = {"f_hz": f}
    for i in (1, 2, 3):
        y = np.load(os.path.join(d, f"y{i}.npy"))
        _, pyy = sig.welch(y, **kw)
        _, pxy = sig.csd(x, y, **kw)
        _, cxy = sig.coherence(x, y, **kw)
        result[f"h1_{i}"] = pxy / pxx
        result[f"h2_{i}"] = pyy / np.conj(pxy)
        result[f"coh_{i}"] = cxy
    np.savez(out, **result)


if __name__ == "__main__":
    main()
