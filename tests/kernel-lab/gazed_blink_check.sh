#!/bin/bash
# The blink switch against real kernel drivers (issue 5): one deliberate
# blink on a replayed sequence gives one pulse on a gpio-sim line and one
# button press on the host-side hidraw of the USB gadget, both from the frame
# where gazed's results say the gesture completed; the ordinary blinks around
# it give nothing.
#
# host:  makes the sequence with gazed-make-sequence (Debian's Grace Hopper
#        photo; an ordinary blink, the gesture, an ordinary blink; truth in
#        SEQ.truth.jsonl) under BUILD_DIR/kernel_lab_blink, then boots the lab
#        once with this script's guest part.
# guest: the gadget of config/gazed-usb-gadget.sh on dummy_udc.0, a reader of
#        the host-side joystick hidraw (gazed-hid-check read, CLOCK_MONOTONIC
#        times), the real gazed with [blink] on, the gesture's field on
#        [gpio] pulse_field (gpio-sim line "gazed_pulse", sampled through
#        sysfs by gazed-gpio-sim-check gesture) and on [hid] joystick button
#        2; then results, truth, log, edges and reports are lined up.
# Usage: gazed_blink_check.sh host BUILD_DIR MAKE_SEQUENCE GAZED GPIO_CHECK HID_CHECK GADGET_SCRIPT [GESTURE]
#        gazed_blink_check.sh guest GAZED GPIO_CHECK HID_CHECK GADGET_SCRIPT SEQ GESTURE [EYE_CLOSE_MODEL]
# GESTURE: blink (the test: a 600 ms deliberate blink), or wink_right /
# wink_left (a 600 ms wink, [blink] wink = true: the same wiring through one
# eye, for when the eye-close model sees only that one close).
# GAZED_LAB_EYE_CLOSE_MODEL (host part) runs gazed with that eye-close model
# instead of the shipped one.
set -u
here=$(cd "$(dirname "$0")" && pwd)
photo=/usr/share/matplotlib/mpl-data/sample_data/grace_hopper.jpg
press_ms=100   # [blink] press_ms, and [gpio] pulse_width_ms: the pulse is that long too
button=2       # [hid] joystick_button_2; button 1 (default "face") is cleared

if [ "${1:-}" = host ]; then
	[ $# -ge 7 ] || { echo "FAIL blink-lab: usage: $0 host BUILD_DIR MAKE_SEQUENCE GAZED GPIO_CHECK HID_CHECK GADGET_SCRIPT [GESTURE]"; exit 1; }
	build=$2 make_sequence=$3 gazed=$4 gpio_check=$5 hid_check=$6 script=$7 gesture=${8:-blink}
	case $gesture in
	blink) middle="blink dur=0.6" ;;
	wink_right) middle="wink right dur=0.6" ;;
	wink_left) middle="wink left dur=0.6" ;;
	*) echo "FAIL blink-lab: gesture '$gesture': blink, wink_right or wink_left"; exit 1 ;;
	esac
	if [ ! -f "$photo" ]; then
		echo "kernel-lab blink: SKIP: no $photo (python3-matplotlib)"
		exit 77
	fi
	dir=$build/kernel_lab_blink
	mkdir -p "$dir" || exit 1
	seq=$dir/$gesture.gzrec
	# The gesture ends 1 s before the second ordinary blink starts: more than
	# refractory_ms (700), so a false trigger there would not be masked.
	scenario="fixate x=0 y=0 z=0 dur=1.0; blink dur=0.15; fixate dur=0.8; $middle; fixate dur=1.0; blink dur=0.25; fixate dur=0.6"
	# Deterministic: made again only when the scenario or the tool changed.
	stamp="$scenario $(sha256sum <"$make_sequence" | cut -c1-16)"
	if [ "$(cat "$seq.stamp" 2>/dev/null)" = "$stamp" ] && [ -f "$seq" ] && [ -f "$seq.truth.jsonl" ]; then
		echo "kernel-lab blink: $seq is up to date: $(tail -n 1 "$dir/$gesture.make.log")"
	else
		rm -f "$seq.stamp"
		t0=$(date +%s.%N)
		if ! "$make_sequence" --photo "$photo" --out "$seq" --fps 30 --seed 5 --scenario "$scenario" >"$dir/$gesture.make.log" 2>&1; then
			tail -n 5 "$dir/$gesture.make.log"
			echo "FAIL blink-lab: gazed-make-sequence failed (see $dir/$gesture.make.log)"
			exit 1
		fi
		echo "$stamp" >"$seq.stamp"
		echo "kernel-lab blink: made $seq in $(awk -v a="$t0" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }') s: $(tail -n 1 "$dir/$gesture.make.log")"
	fi
	model=${GAZED_LAB_EYE_CLOSE_MODEL:-}
	[ -z "$model" ] || [ -f "$model" ] || { echo "FAIL blink-lab: GAZED_LAB_EYE_CLOSE_MODEL=$model does not exist"; exit 1; }
	exec bash "$here/run-kernel-lab.sh" --build-dir "$build" \
		"$here/gazed_blink_check.sh guest $gazed $gpio_check $hid_check $script $seq $gesture $model"
fi

[ "${1:-}" = guest ] && [ $# -ge 7 ] || { echo "FAIL blink-lab: usage: $0 host ... | guest ..."; exit 1; }
gazed=$2 gpio_check=$3 hid_check=$4 script=$5 seq=$6 gesture=$7 model=${8:-}
out=$(mktemp -d)
fail() { echo "FAIL blink-lab: $*"; [ -n "${jr:-}" ] && kill -TERM "$jr" 2>/dev/null; sh "$script" stop >/dev/null 2>&1; exit 1; }
[ -f "$seq" ] && [ -f "$seq.truth.jsonl" ] || fail "no sequence $seq (made by the host part)"
sh "$script" start dummy_udc.0 >"$out/gadget.log" 2>&1 || fail "$script start dummy_udc.0 failed: $(tail -n 2 "$out/gadget.log")"

# The reader holds the host-side joystick node open before gazed writes (the
# host polls the gadget's endpoint only then).
"$hid_check" read joystick "$out/joystick.txt" 2>"$out/reader.log" & jr=$!
for _ in $(seq 100); do
	grep -q open "$out/joystick.txt" 2>/dev/null && break
	sleep 0.1
done
grep -q open "$out/joystick.txt" 2>/dev/null || fail "the reader found no host-side joystick hidraw node: $(cat "$out/reader.log")"

{
	echo "[camera]"
	echo "source = \"replay:$seq\""
	# [tracker] detector_upsample stays at its default, slow as it is under TCG:
	# with 0 the landmarks follow the lids less (docs/BLINK_SWITCH.md).
	echo "[eyes]"
	echo "enabled = true"
	[ -z "$model" ] || echo "eye_close_model = \"$model\""
	echo "[blink]"
	echo "enabled = true"
	echo "press_ms = $press_ms"
	[ "$gesture" = blink ] || echo "wink = true"
	echo "[hid]"
	echo "joystick = \"hidg:hid.joystick\""
	# Rx, Ry = 100 x head yaw, pitch (deg): each report names its frame.
	echo "joystick_rx = \"head.yaw\""
	echo "joystick_rx_range = [-327.67, 327.67]"
	echo "joystick_ry = \"head.pitch\""
	echo "joystick_ry_range = [-327.67, 327.67]"
	echo "joystick_button_1 = \"\""
	echo "joystick_button_$button = \"gesture.$gesture\""
	echo "[gpio]"
	echo "pulse_line = \"gpiod:gazed_pulse\""
	echo "pulse_field = \"gesture.$gesture\""
	echo "pulse_width_ms = $press_ms"
	echo "pulse_min_interval_ms = 0   # a false trigger would pulse too"
} >"$out/gazed.toml"

# gazed runs inside the GPIO check (which makes the gpio-sim chip, samples
# line 0 and wants exactly one pulse of press_ms); its PASS/FAIL lines count.
"$gpio_check" gesture "$gazed" "$out/gazed.toml" "$out" "$press_ms"
gpio_rc=$?
sleep 1   # the last reports of the run reach the reader
kill -TERM $jr; wait $jr; jr=
[ -f "$out/results.jsonl" ] || fail "gazed wrote no results (GPIO check exit $gpio_rc): $(tail -n 3 "$out/gazed.log")"

# Lined up even when the GPIO check failed: its failure says how many pulses,
# this one says what the results and the eye stage saw.
python3 - "$out" "$seq.truth.jsonl" "$gesture" "$button" "$press_ms" <<'PY'
import json, re, sys
out, truth_path, gesture, button, press_ms = sys.argv[1], sys.argv[2], sys.argv[3], int(sys.argv[4]), int(sys.argv[5])
report = open(out + "/check.txt", "w")
def bad(text):
    print(text, file=report); sys.exit(1)
def say(text):
    print(text, file=report)

# Truth: labelled segments (first and last frame of each run of a label).
segments = []
was = {}
for line in list(open(truth_path))[1:]:
    t = json.loads(line)
    for ev in ("blink_deliberate", "blink_ordinary", "wink_right", "wink_left"):
        on = ev in t["events"]
        if on and not was.get(ev):
            segments.append({"event": ev, "first": t["frame"], "last": t["frame"], "t0": t["t_ns"], "t1": t["t_ns"]})
        if on:
            seg = [s for s in segments if s["event"] == ev][-1]
            seg["last"], seg["t1"] = t["frame"], t["t_ns"]
        was[ev] = on
wanted = "blink_deliberate" if gesture == "blink" else gesture
target = [s for s in segments if s["event"] == wanted]
ordinary = [s for s in segments if s["event"] == "blink_ordinary"]
if len(target) != 1 or len(ordinary) != 2:
    bad(f"the sequence's truth has {len(target)} {wanted} and {len(ordinary)} ordinary blinks, expected 1 and 2")
target = target[0]

# Results: exactly one gesture fired, the expected one, when the eyes reopen
# after the truth's segment (flicker_frames + 1 frames; 200 ms allowed).
results = [json.loads(l) for l in open(out + "/results.jsonl")]
fired = [r for r in results if r.get("gestures", {}).get("fired", "none") != "none"]
def closed(r, eye):
    e = (r.get("eyes") or {}).get(eye) or {}
    return bool(e.get("closed"))
seen = [sum(1 for r in results if s["first"] <= r["frame"] <= s["last"] and closed(r, "right") and closed(r, "left"))
        for s in [target] + ordinary]
eyes = (f"the eye stage saw both eyes closed on {seen[0]} of {target['last'] - target['first'] + 1} frames of the "
        f"{wanted} (frames {target['first']}..{target['last']}) and {seen[1]}, {seen[2]} of the ordinary blinks'; right eye "
        f"closed on {sum(1 for r in results if target['first'] <= r['frame'] <= target['last'] and closed(r, 'right'))}")
if len(fired) != 1 or fired[0]["gestures"]["fired"] != gesture:
    bad(f"results.jsonl: gestures fired {[(r['frame'], r['gestures']['fired']) for r in fired]}, expected one "
        f"{gesture}; {eyes}")
f = fired[0]
n = f["frame"]
if not (target["t0"] <= f["t_ns"] <= target["t1"] + 200_000_000):
    bad(f"{gesture} fired at frame {n} (t {f['t_ns'] / 1e9:.3f} s), not as the {wanted} of frames "
        f"{target['first']}..{target['last']} ends")
pressed = [r["frame"] for r in results if r.get("gestures", {}).get("pressed") == gesture]
if not pressed or pressed != list(range(n, n + len(pressed))):
    bad(f"gesture.{gesture} was 1 on frames {pressed}, expected a run from frame {n}")
say(f"results: {len(results)} frames, {gesture} fired once, at frame {n} (t {f['t_ns'] / 1e9:.3f} s, the truth's "
    f"{wanted} is frames {target['first']}..{target['last']}), pressed on frames {pressed[0]}..{pressed[-1]} "
    f"({len(pressed)} frames, press_ms {press_ms}); {eyes}")

# gazed's log: the completing frame's monotonic times.
log = open(out + "/gazed.log").read()
lines = re.findall(r"blink: gesture (\w+) at frame (\d+) .*processed_ns (\d+) written_ns (\d+)", log)
if len(lines) != 1 or lines[0][0] != gesture or int(lines[0][1]) != n:
    bad(f"gazed logged gestures {lines}, expected one {gesture} at frame {n}")
processed, written = int(lines[0][2]), int(lines[0][3])
mean = re.search(r"tracker ([\d.]+) ms/frame mean", log)
frame_ms = float(mean.group(1)) if mean else 0.0

# GPIO: the one pulse (gazed-gpio-sim-check measured its width). The frame
# loop triggers it after frame n's processing and gazed's pulse thread sets
# the line: it rises after processed_ns, and before frame n + 1 could have
# been processed (half a frame after n's sinks were written; frames take
# hundreds of ms under TCG).
edges = [l.split() for l in open(out + "/edges.txt")]
rise = [(int(t), int(g)) for t, v, g in edges if v == "1"]
if len(rise) != 1:
    bad(f"{len(rise)} rising edges on the gpio-sim line")
r, gap = rise[0]
if not (processed <= r and r - gap <= written + 0.5 * frame_ms * 1e6):
    bad(f"the pulse rose {(r - processed) / 1e6:.3f} ms after frame {n}'s processing, "
        f"{(r - written) / 1e6:.3f} ms after its sinks were written (sampling gap {gap / 1e6:.3f} ms; "
        f"half a frame: {frame_ms / 2:.1f} ms)")
say(f"gpio: the pulse rose {(r - processed) / 1e6:.3f} ms after frame {n}'s processing, "
    f"{(r - written) / 1e6:.3f} ms after its sinks were written (sampled within {gap / 1e6:.3f} ms)")

# HID: every report read on the host side; exactly one press of the button
# and its release, no other button ever. Which frame a report is: its Rx, Ry
# are 100 x that frame's head yaw and pitch (2 decimals in the results). The
# first pressed report must be frame n's (not a later pressed frame's, as
# when n's was dropped), read after frame n's processing.
reads = []
for line in open(out + "/joystick.txt"):
    t, rest = line.split(" ", 1)
    if rest.startswith(("open", "closed")):
        continue
    b = bytes.fromhex(rest.replace(" ", "").strip())
    if len(b) != 10 or b[0] != 1:
        bad(f"joystick report {b.hex(' ')}: not a 10-byte report 1")
    reads.append((float(t), int.from_bytes(b[5:7], "little", signed=True),
                  int.from_bytes(b[7:9], "little", signed=True), b[9]))
summary = re.search(r"hid joystick hidg:hid.joystick: (\d+) sent, (\d+) dropped", log)
if not summary:
    bad("no hid summary line in gazed's log")
sent, dropped = map(int, summary.groups())
mask = 1 << (button - 1)
others = sorted({hex(v) for *_, v in reads if v & ~mask})
if others:
    bad(f"buttons other than {button} pressed in reports: {others}")
flags = [bool(v & mask) for *_, v in reads]
presses = sum(1 for i, p in enumerate(flags) if p and (i == 0 or not flags[i - 1]))
releases = sum(1 for i, p in enumerate(flags) if not p and i > 0 and flags[i - 1])
if presses != 1 or releases != 1:
    bad(f"{len(reads)} reports read ({sent} sent, {dropped} dropped): button {button} pressed {presses} and "
        f"released {releases} times, expected once each")
first = flags.index(True)
held = sum(flags)
if held > len(pressed) or (dropped == 0 and (len(reads) != sent or held != len(pressed))):
    bad(f"{len(reads)} of {sent} reports read ({dropped} dropped), button held in {held}, "
        f"gesture.{gesture} 1 on {len(pressed)} frames")
by_frame = {r["frame"]: r for r in results}
def is_frame(report, frame):
    h = by_frame[frame].get("head")
    return bool(h) and abs(report[1] - round(h["yaw_deg"] * 100)) <= 2 and abs(report[2] - round(h["pitch_deg"] * 100)) <= 2
which = [m for m in pressed if is_frame(reads[first], m)]
if which != [n]:
    bad(f"the first pressed report (Rx {reads[first][1]}, Ry {reads[first][2]}) matches frames {which} of the "
        f"pressed frames {pressed[0]}..{pressed[-1]}, expected only frame {n} "
        f"(its head: {by_frame[n].get('head', {}).get('yaw_deg')}, {by_frame[n].get('head', {}).get('pitch_deg')})")
t_press = reads[first][0] * 1e9
if t_press < processed:
    bad(f"the press was read {(processed - t_press) / 1e6:.3f} ms before frame {n} was processed")
say(f"hid: {len(reads)} joystick reports read of {sent} sent ({dropped} dropped); button {button} "
    f"pressed once, in {held} consecutive reports, then released; the first pressed report is frame {n}'s "
    f"(Rx, Ry = its head yaw, pitch x 100), read {(t_press - processed) / 1e6:.3f} ms after its processing, "
    f"{(t_press - written) / 1e6:.3f} ms after its sinks were written (frames take {frame_ms:.1f} ms here)")
PY
check_rc=$?
[ $check_rc -eq 0 ] || fail "$(tail -n 1 "$out/check.txt")"
sed 's/^/  ok: /' "$out/check.txt"
[ $gpio_rc -eq 0 ] || fail "the GPIO check failed (exit $gpio_rc): $(grep -E 'blink:|summary:' "$out/gazed.log" | tail -n 2)"
sh "$script" stop >/dev/null || fail "$script stop failed"
echo "PASS blink-lab: one $gesture on the replay: one pulse on the gpio-sim line and one press of joystick button $button on the host-side hidraw, both from the frame where the results say it completed; the ordinary blinks gave nothing"
rm -rf "$out"
