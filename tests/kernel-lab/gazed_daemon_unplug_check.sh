#!/bin/bash
# Inside the kernel lab: the camera is unplugged under a running gazed (vivid
# unbound from its platform device, as the kernel sees a USB camera go) and
# comes back (bound again). gazed must log the failure, keep running, reopen
# the camera with backoff, deliver frames again, and stop cleanly on SIGTERM.
# Usage: gazed_daemon_unplug_check.sh GAZED_BINARY
set -u
gazed=$1
out=$(mktemp -d)
driver=/sys/bus/platform/drivers/vivid
fail() { echo "FAIL gazed-unplug: $*"; tail -n 5 "$out/log" 2>/dev/null | sed 's/^/  log: /'; exit 1; }
lines() { wc -l < "$out/results.jsonl" 2>/dev/null || echo 0; }
wait_lines() { # wait until more than $1 result lines, up to $2 seconds
	local i=0
	while [ "$(lines)" -le "$1" ] && [ $i -lt $(( $2 * 10 )) ]; do sleep 0.1; i=$((i + 1)); done
	[ "$(lines)" -gt "$1" ]
}
[ -e "$driver/vivid.0" ] || fail "no vivid.0 under $driver"

# Detection without upsampling: vivid shows no face, so it runs every frame,
# and under emulation that is seconds a frame.
printf '[tracker]\ndetector_upsample = 0\n' > "$out/gazed.toml"
"$gazed" --config "$out/gazed.toml" --camera "v4l2:/dev/video0?format=YUYV" --log-level debug \
	--results "$out/results.jsonl" 2> "$out/log" &
pid=$!
wait_lines 2 120 || fail "no frames before the unplug"
echo vivid.0 > "$driver/unbind" || fail "cannot unbind vivid.0"
for i in $(seq 1 600); do grep -q "failed" "$out/log" && break; sleep 0.1; done
grep -q "camera v4l2:/dev/video0?format=YUYV failed" "$out/log" || fail "no failure logged after the unplug"
sleep 1
kill -0 $pid 2>/dev/null || fail "gazed exited after the unplug"
before=$(lines)
echo vivid.0 > "$driver/bind" || fail "cannot bind vivid.0 again"
for i in $(seq 1 300); do grep -q "is back after" "$out/log" && break; sleep 0.1; done
grep -q "is back after" "$out/log" || fail "camera not reopened after it came back"
wait_lines "$before" 120 || fail "no frames after the camera came back"
kill -TERM $pid
wait $pid
rc=$?
[ $rc -eq 0 ] || fail "gazed exited $rc on SIGTERM"
grep -q "1 camera reopens" "$out/log" || fail "summary does not count the reopen"
echo "PASS gazed-unplug: failure logged, gazed kept running, $(grep -o 'is back after [0-9.]* s' "$out/log"), $before lines before and $(lines) after, SIGTERM exit 0"
rm -rf "$out"
