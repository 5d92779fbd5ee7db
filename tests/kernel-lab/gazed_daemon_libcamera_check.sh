#!/bin/bash
# Inside the kernel lab (with systemd-udevd running): the real gazed binary
# capturing from vimc through its libcamera backend, one JSON result per
# frame (MODE libcamera); or `--camera auto` with vivid unbound, which must
# skip vimc's media-controller video nodes (plain V4L2 cannot stream them)
# and take libcamera: (MODE auto). vimc's test pattern holds no face. One
# mode a run: each gazed start loads the landmark model (~45 s under TCG).
# MODE unplug: vimc unbound and bound again while gazed streams from it.
# Usage: gazed_daemon_libcamera_check.sh GAZED_BINARY libcamera|auto|unplug
set -u
gazed=$1
mode=${2:-libcamera}
out=$(mktemp -d)
frames=8
fail() { echo "FAIL $1: $2"; tail -n 5 "$out/log" 2>/dev/null | sed 's/^/  log: /'; exit 1; }
# Small frames (vimc scales a sensor width that is a multiple of 4 by 3) and
# no detector upsampling: under emulation detection on a faceless frame costs
# seconds. No eye stage: it needs trained models this test is not about.
printf '[camera]\nwidth = 480\nheight = 360\n[tracker]\ndetector_upsample = 0\n[eyes]\nenabled = false\n' \
	> "$out/gazed.toml"

check_run() { # name: checks results.jsonl and the log of the last run
	local lines
	lines=$(wc -l < "$out/results.jsonl")
	[ "$lines" -eq $frames ] || fail "$1" "$lines result lines, expected $frames"
	awk -F'"t_ns":' '{ split($2, a, ","); t = a[1] + 0; if (NR > 1 && t <= last) exit 1; last = t }' \
		"$out/results.jsonl" || fail "$1" "t_ns not strictly increasing"
	grep -q '"face":true' "$out/results.jsonl" && fail "$1" "a face reported in vimc's test pattern"
	grep -q "summary: camera libcamera:.*, $frames frames" "$out/log" ||
		fail "$1" "the summary does not say $frames frames from libcamera:"
}

start=$(date +%s.%N)
if [ "$mode" = libcamera ]; then
"$gazed" --config "$out/gazed.toml" --camera libcamera: --frames $frames \
	--results "$out/results.jsonl" 2> "$out/log" || fail gazed-libcamera "gazed exited $?"
check_run gazed-libcamera
took=$(awk -v a="$start" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }')
echo "PASS gazed-libcamera: $frames frames from vimc through gazed's libcamera backend in $took s, exit 0, t_ns increasing; $(grep -o 'camera libcamera:[^:]*: [0-9x]* at' "$out/log" | head -1); $(grep -o 'summary:.*' "$out/log")"
rm -rf "$out"
exit 0
fi

if [ "$mode" = unplug ]; then
# vimc unbound while gazed streams from it, then bound again: gazed must
# notice, reopen the camera (a new gazed-libcamera-helper) and go on to the
# frame count it was asked for.
frames=16
vimc=/sys/bus/platform/drivers/vimc
[ -e "$vimc/vimc.0" ] || fail gazed-unplug "no vimc.0 under $vimc"
"$gazed" --config "$out/gazed.toml" --camera libcamera: --frames $frames \
	--results "$out/results.jsonl" 2> "$out/log" &
pid=$!
for _ in $(seq 600); do
	[ "$(wc -l < "$out/results.jsonl" 2>/dev/null || echo 0)" -ge 4 ] && break
	kill -0 $pid 2>/dev/null || break
	sleep 0.1
done
before=$(wc -l < "$out/results.jsonl" 2>/dev/null || echo 0)
[ "$before" -ge 4 ] || { kill $pid; fail gazed-unplug "only $before results before the unplug"; }
echo vimc.0 > "$vimc/unbind" || { kill $pid; fail gazed-unplug "cannot unbind vimc.0"; }
sleep 2
echo vimc.0 > "$vimc/bind" || { kill $pid; fail gazed-unplug "cannot bind vimc.0 again"; }
for _ in $(seq 1200); do kill -0 $pid 2>/dev/null || break; sleep 0.1; done
if kill -0 $pid 2>/dev/null; then kill $pid; fail gazed-unplug "gazed still running 120 s after vimc.0 was bound again"; fi
wait $pid || fail gazed-unplug "gazed exited $?"
check_run gazed-unplug
grep -q "camera libcamera: is back after" "$out/log" || fail gazed-unplug "the log does not say the camera is back"
grep -q "summary:.* 1 camera reopens" "$out/log" || fail gazed-unplug "the summary does not count 1 camera reopen"
echo "PASS gazed-unplug: $before results, vimc.0 unbound for 2 s and bound again, then the rest of the $frames frames; $(grep -o 'camera libcamera: is back after [0-9.]* s' "$out/log"); $(grep -o '[0-9]* camera reopens' "$out/log")"
rm -rf "$out"
exit 0
fi

# --camera auto: vivid (a plain V4L2 camera) away, so only vimc is left.
driver=/sys/bus/platform/drivers/vivid
[ -e "$driver/vivid.0" ] || fail gazed-auto "no vivid.0 under $driver"
echo vivid.0 > "$driver/unbind" || fail gazed-auto "cannot unbind vivid.0"
rm -f "$out/results.jsonl"
"$gazed" --config "$out/gazed.toml" --camera auto --frames $frames --log-level debug \
	--results "$out/results.jsonl" 2> "$out/log"
rc=$?
echo vivid.0 > "$driver/bind" || fail gazed-auto "cannot bind vivid.0 again"
[ $rc -eq 0 ] || fail gazed-auto "gazed --camera auto exited $rc"
check_run gazed-auto
grep -q "camera v4l2:/dev/video" "$out/log" &&
	fail gazed-auto "auto tried a vimc video node through plain V4L2"
echo "PASS gazed-auto: with vivid unbound, --camera auto skipped vimc's media-controller nodes ($(ls /dev/video* | tr '\n' ' ')) and took libcamera:, $frames frames"
rm -rf "$out"
