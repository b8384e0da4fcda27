#!/usr/bin/env bash
# Renders an HTML report in headless Chromium and checks what a reader would see.
#
#   tests/browser/screenshot.sh REPORT.html OUT.png [HEADING...]
#
# Fails (exit 1) when Chromium exits non-zero, the screenshot is missing or blank (one colour,
# or almost nothing but the background), the DOM lacks one of the headings (default: the
# sections of report.html), or the page logged an uncaught error or a failed resource load.
# WINDOW_SIZE=W,H overrides the 1400,2600 window (e.g. 1400,7000 for a whole report).
# Needs Debian's `chromium` (or CHROMIUM=/path/to/chrome) and python3 (standard library only).
set -euo pipefail

if [ $# -lt 2 ]; then
    echo "usage: $0 REPORT.html OUT.png [HEADING...]" >&2
    exit 2
fi
report=$1
out=$2
shift 2
if [ $# -gt 0 ]; then
    headings=("$@")
else
    headings=("Experiment" "Links" "Modes" "Transfer functions" "Free decays" "Violin modes" "Fit diagnostics")
fi
chromium=${CHROMIUM:-chromium}
[ -f "$report" ] || { echo "screenshot: $report: no such file" >&2; exit 2; }
url="file://$(realpath "$report")"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

run_chromium() {
    "$chromium" --headless --no-sandbox --disable-gpu --disable-quic --no-first-run \
        --disable-background-networking --disable-component-update --disable-sync \
        --user-data-dir="$(mktemp -d -p "$work")" --enable-logging=stderr --v=0 \
        --window-size="${WINDOW_SIZE:-1400,2600}" --hide-scrollbars "$@" "$url"
}

rm -f "$out"
if ! run_chromium --screenshot="$out" >"$work/shot.out" 2>"$work/shot.err"; then
    echo "screenshot: chromium failed:" >&2
    tail -20 "$work/shot.err" >&2
    exit 1
fi
[ -s "$out" ] || { echo "screenshot: $out was not written" >&2; tail -20 "$work/shot.err" >&2; exit 1; }

if ! run_chromium --dump-dom >"$work/dom.html" 2>"$work/dom.err"; then
    echo "screenshot: chromium --dump-dom failed:" >&2
    tail -20 "$work/dom.err" >&2
    exit 1
fi
for h in "${headings[@]}"; do
    if ! grep -q ">$h</h[12]>\|>$h ([0-9]*)</h[12]>" "$work/dom.html"; then
        echo "screenshot: the page has no heading \"$h\"" >&2
        exit 1
    fi
done
if grep -h "Uncaught\|net::ERR_" "$work/shot.err" "$work/dom.err" >&2; then
    echo "screenshot: the page logged errors (above)" >&2
    exit 1
fi

python3 - "$out" <<'PY'
"""Decodes the PNG with zlib and struct only and fails when it is blank."""
import struct
import sys
import zlib

path = sys.argv[1]
data = open(path, "rb").read()
if data[:8] != b"\x89PNG\r\n\x1a\n":
    sys.exit(f"screenshot: {path} is not a PNG")
pos, idat, ihdr = 8, [], None
while pos < len(data):
    (length,) = struct.unpack(">I", data[pos:pos + 4])
    kind = data[pos + 4:pos + 8]
    body = data[pos + 8:pos + 8 + length]
    if kind == b"IHDR":
        ihdr = struct.unpack(">IIBBBBB", body)
    elif kind == b"IDAT":
        idat.append(body)
    pos += 12 + length
width, height, depth, colour, _, _, interlace = ihdr
channels = {0: 1, 2: 3, 4: 2, 6: 4}.get(colour)
if depth != 8 or channels is None or interlace:
    sys.exit(f"screenshot: unsupported PNG (depth {depth}, colour type {colour}, interlace {interlace})")
raw = zlib.decompress(b"".join(idat))
stride = width * channels
prev = bytearray(stride)
counts = {}
for y in range(height):
    start = y * (stride + 1)
    f = raw[start]
    row = bytearray(raw[start + 1:start + 1 + stride])
    bpp = channels
    if f == 1:
        for i in range(bpp, stride):
            row[i] = (row[i] + row[i - bpp]) & 255
    elif f == 2:
        row = bytearray((a + b) & 255 for a, b in zip(row, prev))
    elif f == 3:
        for i in range(stride):
            left = row[i - bpp] if i >= bpp else 0
            row[i] = (row[i] + ((left + prev[i]) >> 1)) & 255
    elif f == 4:
        for i in range(stride):
            a = row[i - bpp] if i >= bpp else 0
            b = prev[i]
            c = prev[i - bpp] if i >= bpp else 0
            p = a + b - c
            pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
            row[i] = (row[i] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
    # Count colours on every 4th pixel of every 4th row: enough to tell a page from a blank.
    if y % 4 == 0:
        for x in range(0, width, 4):
            px = bytes(row[x * channels:(x + 1) * channels])
            counts[px] = counts.get(px, 0) + 1
    prev = row
total = sum(counts.values())
background = max(counts.values())
ink = 1.0 - background / total
if len(counts) < 3 or ink < 0.01:
    sys.exit(f"screenshot: {path} looks blank: {len(counts)} colours, {ink:.2%} non-background pixels")
print(f"screenshot: {path}: {width}x{height}, {len(counts)} colours, {ink:.1%} non-background pixels")
PY
