#!/usr/bin/env bash
# Fills fuzz/corpus/TARGET/ with the seed inputs of every fuzz target, from the fixtures (valid
# and bad) and fuzz/seeds/. The experiment seeds name `runs/run.mcap`, the recording the
# experiment target puts beside them. Needs a release build of ident for the summary seed.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
root="$(cd "$here/.." && pwd)"
corpus="$here/corpus"
mkdir -p "$corpus"/{mcap,csv,parquet,experiment,simulation_spec,summary}
find "$root/fixtures" -name '*.mcap' -size -300k -exec cp -t "$corpus/mcap" --backup=numbered {} +
cp "$root"/fixtures/bad/recordings/*.csv "$here/seeds/seed.csv" "$corpus/csv/"
cp "$here/seeds/seed.parquet" "$root"/fixtures/pyarrow-parquet/*.parquet "$corpus/parquet/"
i=0
for m in "$root"/fixtures/*/experiment.toml "$root"/fixtures/bad/experiments/*/experiment.toml; do
    sed -E 's|^file = "runs/[^"]*"|file = "runs/run.mcap"|' "$m" > "$corpus/experiment/$i.toml"
    i=$((i + 1))
done
cp "$root"/fixtures/specs/*.toml "$root"/tests/specs/*.toml "$corpus/simulation_spec/"
target="${CARGO_TARGET_DIR:-$root/target}"
tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
(cd "$root" && cargo build --quiet --release --bin ident)
for f in one-mass three-mass zsrm; do
    "$target/release/ident" run "$root/fixtures/$f" --out "$tmp/$f" --quiet
    cp "$tmp/$f/summary.json" "$corpus/summary/$f.json"
done
