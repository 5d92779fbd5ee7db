#!/bin/bash
# The blink switch over several seeds of the scenario tests' scripts
# (docs/BLINK_SWITCH.md): the winks script (left wink, right wink, double
# blink, deliberate blink) and 20 ordinary blinks, each made with
# gazed-make-sequence from Debian's Grace Hopper photo, then replayed through
# the real gazed with the gestures on. Prints per sequence what fired in each
# labelled segment, and a total.
# Usage: tools/eval-blink-seeds.sh [BUILD_DIR [OUT_DIR [SEEDS...]]]
#   (defaults build/default, /tmp/gazed-blink-seeds, seeds 5..12)
# Extra [blink] / [eyes] keys for gazed: GAZED_BLINK_KEYS="flicker_frames = 1"
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${1:-build/default}
OUT=${2:-/tmp/gazed-blink-seeds}
shift $(( $# < 2 ? $# : 2 ))
SEEDS=("$@")
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(5 6 7 8 9 10 11 12)
PHOTO=/usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg
[ -f "$PHOTO" ] || { echo "eval-blink-seeds: $PHOTO missing (apt install python3-matplotlib)" >&2; exit 77; }
cmake --build "$BUILD_DIR" --target gazed gazed-make-sequence > /dev/null
mkdir -p "$OUT"

# The winks script is test_blink_scenario's WinksAndDoubleBlinksToldApart;
# the ordinary one 20 blinks of 100..300 ms, 0.9 s apart (fixed durations).
WINKS="fixate x=0 y=0 z=0 dur=1.2; wink left dur=0.6; fixate dur=1.2; wink right dur=0.6; fixate dur=1.2; double_blink dur=0.15 gap=0.12; fixate dur=1.2; blink dur=0.6; fixate dur=1.2"
ORDINARY="fixate x=0 y=0 z=0 dur=1.2"
for d in 0.25 0.30 0.25 0.25 0.30 0.10 0.15 0.20 0.10 0.25 0.15 0.30 0.20 0.10 0.25 0.15 0.20 0.30 0.10 0.20; do
	ORDINARY+="; blink dur=$d; fixate dur=0.9"
done
printf '[blink]\nenabled = true\nwink = true\ndouble_blink = true\neyes_open = true\n%s\n' \
	"${GAZED_BLINK_KEYS:-}" > "$OUT/gazed.toml"

run() {	# NAME SCRIPT SEED
	local rec="$OUT/$1-$3.gzrec"
	"$BUILD_DIR/tools/gazed-make-sequence" --photo "$PHOTO" --out "$rec" --fps 30 --seed "$3" \
		--scenario "$2" > "$OUT/$1-$3.make.log" 2>&1
	"$BUILD_DIR/daemon/gazed" --config "$OUT/gazed.toml" --camera "replay:$rec" \
		--results "$OUT/$1-$3.results.jsonl" > "$OUT/$1-$3.log" 2>&1
}
for seed in "${SEEDS[@]}"; do
	run winks "$WINKS" "$seed"
	run ordinary "$ORDINARY" "$seed"
done

python3 - "$OUT" "${SEEDS[@]}" <<'EOF'
import json, sys
out, seeds = sys.argv[1], sys.argv[2:]
WANT = {"wink_left": "wink_left", "wink_right": "wink_right", "double_blink": "double_blink",
        "blink_deliberate": "blink"}

def segments(truth):
    rows = [json.loads(l) for l in open(truth)][1:]
    segs, cur = [], None
    for t in rows:
        names = [e.split()[0] for e in t.get("events", []) if e.split()[0] in WANT or e == "blink_ordinary"]
        name = names[0] if names else None
        if name and (cur is None or cur[0] != name):
            cur = [name, t["frame"], t["frame"]]
            segs.append(cur)
        elif name:
            cur[2] = t["frame"]
        else:
            cur = None
    return segs

def fired(results):
    return [(r["frame"], r["gestures"]["fired"]) for r in map(json.loads, open(results))
            if r.get("gestures", {}).get("fired", "none") != "none"]

# A gesture belongs to a segment when it fires in it or up to 7 frames after
# (it fires flicker_frames + 1 frames after the eyes reopen).
right, ordinary_blinks, false_triggers = 0, 0, 0
for seed in seeds:
    base = f"{out}/winks-{seed}"
    segs, got = segments(base + ".gzrec.truth.jsonl"), fired(base + ".results.jsonl")
    cells, ok = [], True
    for name, a, b in segs:
        if name not in WANT:
            continue
        here = [g for f, g in got if a <= f <= b + 7]
        cells.append(f"{WANT[name]}: {'+'.join(here) or '-'}")
        ok = ok and here == [WANT[name]]
    extra = [(f, g) for f, g in got if not any(a <= f <= b + 7 for n, a, b in segs if n in WANT)]
    ok = ok and not extra
    right += ok
    print(f"winks seed {seed}: {'all four right' if ok else 'WRONG'}; " + ", ".join(cells) +
          (f"; also fired {extra}" if extra else ""))
    base = f"{out}/ordinary-{seed}"
    segs, got = segments(base + ".gzrec.truth.jsonl"), fired(base + ".results.jsonl")
    n = sum(1 for s in segs if s[0] == "blink_ordinary")
    ordinary_blinks += n
    false_triggers += len(got)
    print(f"ordinary seed {seed}: {n} ordinary blinks, gestures fired {got or 'none'}")
print(f"eval-blink-seeds: winks script all four right on {right} of {len(seeds)} seeds; "
      f"ordinary: {false_triggers} gestures on {ordinary_blinks} ordinary blinks")
EOF
