#!/usr/bin/env bash
# The main job on its embedded default: installs what is needed, builds, and
# runs gazed on a camera where one is usable, otherwise on the bundled replay
# (a real face photo animated at build time). Shows what it sees: annotated
# PNG frames in out/demo/frames, results in out/demo/results.jsonl, and a
# printed summary.
set -euo pipefail
cd "$(dirname "$0")/.."

./tools/install-deps.sh
cmake --preset default >/dev/null
cmake --build --preset default

out=out/demo
rm -rf "$out"
mkdir -p "$out"
./build/default/daemon/gazed --camera auto --frames "${GAZED_DEMO_FRAMES:-90}" \
	--results "$out/results.jsonl" --annotate "$out/frames"

frames=$(ls "$out/frames" | wc -l)
faces=$(grep -c '"face":true' "$out/results.jsonl" || true)
echo
echo "demo: $frames annotated frames in $out/frames (landmarks, face box, head axes: x red, y green, z blue)"
echo "demo: a face in $faces of $(wc -l < "$out/results.jsonl") frames; per-frame results in $out/results.jsonl"
echo "demo: first result: $(head -c 200 "$out/results.jsonl")..."
