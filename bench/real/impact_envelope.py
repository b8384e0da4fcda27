"""Independent damping of two modes of the measured hammer hits (impact_hits_1-3.csv), the
way an engineer checks a ring-down by hand: each hit's response band-passed around the mode
(4th-order Butterworth, +-3 %, forward and backward), its Hilbert envelope fitted by a straight
line in log amplitude over 0.05-0.8 s after the hit, zeta = -slope / (2 pi f). No code of ident.

Usage: python3 bench/real/impact_envelope.py DATA_DIR   (numpy and scipy; prints JSON)
"""
import json
import sys

import numpy as np
from scipy.signal import butter, hilbert, sosfiltfilt

FS = 25600
MODES_HZ = [900.4, 2640.26]  # read off the FRF's peaks


def main(data_dir):
    d = np.loadtxt(f"{data_dir}/impact_hits_1-3.csv", delimiter=",", skiprows=1)
    out = []
    for f0 in MODES_HZ:
        zetas = []
        for h in range(3):
            y = d[h * FS:(h + 1) * FS, 2]
            sos = butter(4, [f0 * 0.97, f0 * 1.03], btype="band", fs=FS, output="sos")
            e = np.abs(hilbert(sosfiltfilt(sos, y)))
            t = np.arange(len(e)) / FS
            m = (t > 0.05) & (t < 0.8)
            slope = np.polyfit(t[m], np.log(e[m]), 1)[0]
            zetas.append(-slope / (2 * np.pi * f0))
        out.append({"f_hz": f0, "zeta": float(np.mean(zetas)), "zeta_per_hit": zetas})
    import scipy

    print(json.dumps({"source": f"numpy {np.__version__}, scipy {scipy.__version__}", "modes": out}, indent=1))


if __name__ == "__main__":
    main(sys.argv[1])
