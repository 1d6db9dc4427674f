#!/usr/bin/env bash
# `make check-arm64-parity`: does the segmenter give the Pi the same answer as the host? The unit
# tests compare each SIMD model with OpenCV on the same architecture; this compares the two
# architectures. One synthetic scene (poolcap synth), scored by poolcap-segeval built for amd64
# (BUILD, default build/) and for arm64 (build-arm64/firmware, run under qemu), every model: the
# score lines (without the timings) and the saved masks must be identical.
# Last line: `arm64-parity: models=N scores_identical=N masks_identical=M/M`; non-zero on a difference.
set -uo pipefail
cd "$(dirname "$0")/.."
ARM64_DIR=${ARM64_DIR:-build-arm64}
host_bin="${BUILD:-build}/tools/segeval/poolcap-segeval"
arm_bin="$ARM64_DIR/firmware/tools/segeval/poolcap-segeval"
for f in "$host_bin" "$arm_bin"; do
  [ -x "$f" ] || { echo "arm64-parity: $f is missing: run make build and make check-arm64 first" >&2; exit 1; }
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# 3 s at 60 frames/s (1 s empty pool for the warm-up): long enough to score every model.
nice -n 19 .venv/bin/poolcap synth --profile front_crawl --seconds 3 --empty-seconds 1 --fps 60 \
  --size 1280x720 --seed 7 -o "$work/scene" -q || { echo "arm64-parity: poolcap synth failed" >&2; exit 1; }
mkdir -p "$work/amd64" "$work/arm64"
models=mog2,knn,cnt,gsoc
nice -n 19 "$host_bin" "$work/scene.v4l2rec" --truth "$work/scene.truth.npz" --models "$models" \
  --workers 1 --save-masks "$work/amd64" > "$work/amd64.txt" 2>&1 || { cat "$work/amd64.txt"; exit 1; }
nice -n 19 qemu-aarch64-static -L "$ARM64_DIR/sysroot" "$arm_bin" "$work/scene.v4l2rec" \
  --truth "$work/scene.truth.npz" --models "$models" --workers 1 --save-masks "$work/arm64" \
  > "$work/arm64.txt" 2>&1 || { cat "$work/arm64.txt"; exit 1; }

# The score fields, without the timing fields (cpu_ms_per_frame, *_ms, fps) that differ by nature.
scores() { sed -E 's/ (cpu_ms_per_frame|[a-z]+_ms|fps)=[0-9.]+//g' "$1" | grep '^segeval: model='; }
n=0; same=0
while IFS= read -r line; do
  n=$((n + 1))
  model=$(sed -E 's/.*model=([a-z0-9]+).*/\1/' <<< "$line")
  other=$(scores "$work/arm64.txt" | grep -F "model=$model ")
  if [ "$line" = "$other" ]; then same=$((same + 1))
  else echo "arm64-parity: $model differs"; echo "  amd64: $line"; echo "  arm64: $other"; fi
done < <(scores "$work/amd64.txt")
masks=0; masks_same=0
for f in "$work"/amd64/*; do
  [ -f "$f" ] || continue
  masks=$((masks + 1))
  if cmp -s "$f" "$work/arm64/$(basename "$f")"; then masks_same=$((masks_same + 1))
  else echo "arm64-parity: mask $(basename "$f") differs"; fi
done
scores "$work/arm64.txt" | sed 's/^segeval:/arm64-parity: arm64/'
echo "arm64-parity: models=$n scores_identical=$same masks_identical=$masks_same/$masks"
[ "$n" -gt 0 ] && [ "$same" = "$n" ] && [ "$masks" -gt 0 ] && [ "$masks_same" = "$masks" ]
