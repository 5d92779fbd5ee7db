#!/bin/bash
# The head (or gaze) pointer over several seeds of pointer_scenario's
# recordings (docs/POINTER.md): the same script (9 + 4 calibration targets, 6
# test fixations) made with a different sensor-noise seed each, run through the
# real gazed as `pointer_scenario run DIR SOURCE`, one table row per seed with
# its figures against the scenario's limits.
# Usage: tools/eval-pointer-seeds.sh [BUILD_DIR [OUT_DIR [SEEDS...]]]
#   (defaults build/default, /tmp/gazed-pointer-seeds, seeds 1-3 and 5-14)
# Extra lines for the run's [tracker] / [pointer] / [eyes] sections (to compare
# settings): GAZED_SCENARIO_TRACKER_KEYS, GAZED_SCENARIO_POINTER_KEYS,
# GAZED_SCENARIO_EYES_KEYS.
# Each seed's recordings take about 500 MB of OUT_DIR (250 MB for a still head).
# GAZED_POINTER_SOURCE=gaze runs the gaze pointer (its recording needs
# ../shared/data); head by default. GAZED_POINTER_HEAD=still makes the gaze
# recordings with a head that does not follow the targets (gaze only);
# GAZED_POINTER_HEAD=moved the still calibration, then the test fixations with
# the head turned by GAZED_POINTER_TURN="YAW PITCH" degrees (default "10 -6"),
# and GAZED_POINTER_SOURCE=gaze-drift (moved only) re-centres the calibration on
# the turned head first (drift_on_start; docs/POINTER.md, "The head moved after
# the calibration"), the "moved" column giving by how much.
# GAZED_POINTER_HEAD=moved-sweep adds a head sweep to the calibration (docs/
# POINTER.md, "Head compensation"), for the sources gaze-sweep (the test
# fixations after it) and gaze-sweep-drift (a drift correction after it).
# GAZED_POINTER_SOURCE may name several sources ("gaze gaze-drift"): each
# seed's recordings are made once and run with each, a row each.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=${1:-build/default}
OUT=${2:-/tmp/gazed-pointer-seeds}
shift $(( $# < 2 ? $# : 2 ))
SEEDS=("$@")
read -r -a SOURCES <<< "${GAZED_POINTER_SOURCE:-head}"
HEAD=${GAZED_POINTER_HEAD:-follow}
for SOURCE in "${SOURCES[@]}"; do
	case "$SOURCE" in
	head | gaze) [ "$HEAD" != moved-sweep ] ||
		{ echo "eval-pointer-seeds: GAZED_POINTER_HEAD=moved-sweep needs gaze-sweep or gaze-sweep-drift, not '$SOURCE'" >&2; exit 2; } ;;
	gaze-drift) [ "$HEAD" = moved ] ||
		{ echo "eval-pointer-seeds: GAZED_POINTER_SOURCE=gaze-drift needs GAZED_POINTER_HEAD=moved" >&2; exit 2; } ;;
	gaze-sweep | gaze-sweep-drift) [ "$HEAD" = moved-sweep ] ||
		{ echo "eval-pointer-seeds: GAZED_POINTER_SOURCE=$SOURCE needs GAZED_POINTER_HEAD=moved-sweep" >&2; exit 2; } ;;
	*) echo "eval-pointer-seeds: GAZED_POINTER_SOURCE must be head, gaze, gaze-drift, gaze-sweep or gaze-sweep-drift, not '$SOURCE'" >&2; exit 2 ;;
	esac
done
case "$HEAD" in
follow) STILL=() ;;
still) STILL=(still)
	[ "${SOURCES[*]}" = gaze ] || { echo "eval-pointer-seeds: GAZED_POINTER_HEAD=still needs GAZED_POINTER_SOURCE=gaze" >&2; exit 2; } ;;
moved | moved-sweep) read -r -a TURN <<< "${GAZED_POINTER_TURN:-10 -6}"
	[ ${#TURN[@]} -eq 2 ] || { echo "eval-pointer-seeds: GAZED_POINTER_TURN must be \"YAW PITCH\", not '${GAZED_POINTER_TURN}'" >&2; exit 2; }
	STILL=("$HEAD" "${TURN[@]}")
	[[ " ${SOURCES[*]} " != *" head "* ]] || { echo "eval-pointer-seeds: GAZED_POINTER_HEAD=$HEAD needs a gaze source" >&2; exit 2; } ;;
*) echo "eval-pointer-seeds: GAZED_POINTER_HEAD must be follow, still, moved or moved-sweep, not '$HEAD'" >&2; exit 2 ;;
esac
[ ${#SEEDS[@]} -gt 0 ] || SEEDS=(1 2 3 5 6 7 8 9 10 11 12 13 14)
cmake --build "$BUILD_DIR" --target gazed gazed-make-sequence pointer_scenario > /dev/null
mkdir -p "$OUT"

# One figure of a run's log: the number before the unit on the line that names it.
figure() { grep -F "$2" "$1" | awk '{ for (i = 1; i < NF; ++i) if ($(i + 1) == "limit") { print $(i - 1); exit } }'; }

printf '%-5s %-17s %-9s %-10s %-10s %-10s %-8s %-9s %s\n' seed source valid_px fix_mean fix_max jitter_px lag_s moved_deg result
declare -A passed
for SOURCE in "${SOURCES[@]}"; do passed[$SOURCE]=0; done
for seed in "${SEEDS[@]}"; do
	dir="$OUT/seed$seed"
	"$BUILD_DIR/tests/pointer_scenario" make "$dir" "$seed" "${STILL[@]}" > "$dir.make.log" 2>&1 ||
		{ echo "eval-pointer-seeds: seed $seed: make failed, see $dir.make.log" >&2; exit 1; }
	for SOURCE in "${SOURCES[@]}"; do
		log="$dir.$SOURCE.log"
		result=pass
		"$BUILD_DIR/tests/pointer_scenario" run "$dir" "$SOURCE" > "$log" 2>&1 || result=FAIL
		[ "$result" = pass ] && passed[$SOURCE]=$((passed[$SOURCE] + 1))
		moved=$(grep -o 'drift correction done: the calibration moved by [0-9.]*' "$log" | awk '{ print $NF }' || true)
		printf '%-5s %-17s %-9s %-10s %-10s %-10s %-8s %-9s %s\n' "$seed" "$SOURCE" \
			"$(figure "$log" "validation error (px)")" \
			"$(figure "$log" "fixation error, mean")" \
			"$(figure "$log" "fixation error, max")" \
			"$(figure "$log" "jitter during fixations")" \
			"$(figure "$log" "lag after a target change")" "${moved:--}" "$result"
	done
done
for SOURCE in "${SOURCES[@]}"; do
	echo "eval-pointer-seeds: $SOURCE pointer ($HEAD head) within every limit on ${passed[$SOURCE]} of ${#SEEDS[@]} seeds" \
	     "(limits: validation 75 px, test fixations 60 px mean / 100 px max, jitter 8 px, lag 0.25 s)"
done
