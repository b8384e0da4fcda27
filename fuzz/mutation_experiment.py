"""The mutation experiment of the reader-hardening work: randomly damaged copies of the
fixtures' recordings given to `ident inspect FILE --json`; every outcome must be exit 0 or 2
and no panic or abort message.

Usage: python3 fuzz/mutation_experiment.py IDENT_BINARY [N_MUTANTS] [SEED]
Prints one JSON line with the tally; exits 1 if any mutant crashed.
"""

import json
import pathlib
import random
import subprocess
import sys
import tempfile

root = pathlib.Path(__file__).resolve().parent.parent
ident = sys.argv[1]
n = int(sys.argv[2]) if len(sys.argv) > 2 else 1500
rng = random.Random(int(sys.argv[3]) if len(sys.argv) > 3 else 1)

seeds = [
    p
    for ext in ("mcap", "csv", "parquet")
    for p in sorted((root / "fixtures").rglob(f"*.{ext}"))
    if p.stat().st_size < 400_000 and "bad" not in p.parts
]


def mutate(data: bytearray) -> bytearray:
    kind = rng.choice(["flip", "overwrite", "truncate", "splice", "duplicate"])
    if kind == "flip":
        for _ in range(rng.randint(1, 8)):
            i = rng.randrange(len(data))
            data[i] ^= 1 << rng.randrange(8)
    elif kind == "overwrite":
        i = rng.randrange(len(data))
        for j in range(i, min(len(data), i + rng.randint(1, 8))):
            data[j] = rng.choice([0, 0xFF, 0x7F, 0x80, rng.randrange(256)])
    elif kind == "truncate":
        del data[rng.randrange(len(data)) :]
    elif kind == "splice":
        other = bytearray(rng.choice(seeds).read_bytes())
        i, j = rng.randrange(len(data)), rng.randrange(len(other))
        data[i:] = other[j:]
    else:
        i = rng.randrange(len(data))
        j = min(len(data), i + rng.randint(1, 4096))
        data[j:j] = data[i:j]
    return data


tally = {"exit_0": 0, "exit_2": 0, "crashed": 0}
crashes = []
with tempfile.TemporaryDirectory() as tmp:
    for k in range(n):
        seed = rng.choice(seeds)
        path = pathlib.Path(tmp) / f"m{k}{seed.suffix}"
        path.write_bytes(mutate(bytearray(seed.read_bytes())))
        try:
            r = subprocess.run(
                [ident, "inspect", str(path), "--json"],
                capture_output=True,
                text=True,
                errors="replace",
                timeout=30,
            )
            code, err = r.returncode, r.stderr
        except subprocess.TimeoutExpired:
            code, err = "timeout", ""
        bad = any(s in err for s in ("panicked", "internal error", "memory allocation"))
        if code in (0, 2) and not bad:
            tally[f"exit_{code}"] += 1
        else:
            tally["crashed"] += 1
            keep = root / "fuzz" / "artifacts" / "mutation"
            keep.mkdir(parents=True, exist_ok=True)
            (keep / path.name).write_bytes(path.read_bytes())
            crashes.append({"mutant": path.name, "seed": seed.name, "exit": code, "stderr": err[:300]})
        path.unlink()
print(json.dumps({"mutants": n, **tally, "crashes": crashes[:5]}))
sys.exit(1 if crashes else 0)
