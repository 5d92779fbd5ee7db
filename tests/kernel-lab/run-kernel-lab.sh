#!/bin/bash
# gazed kernel lab: runs test programs inside a real Debian kernel booted under
# qemu-system-x86_64 (TCG, no KVM needed), with the kernel's own test drivers
# (vivid: a V4L2 camera) loaded. The host's root is shared read-only over
# virtio-9p and the guest switch_roots into it, so the freshly built host
# binaries run unchanged; their output comes back through a second, writable
# 9p share.
#
# Usage: run-kernel-lab.sh [--build-dir DIR] PROGRAM [PROGRAM ...]
#   Each PROGRAM is an absolute path (arguments may follow, quoted as one
#   word: "prog --frames 10"). It passes if it exits 0, prints at least one
#   line starting "PASS" and none starting "FAIL".
#
# Exit: 0 every program passed; 1 anything failed (including a missing
# kernel package or a guest that hangs); 77 only when qemu itself cannot run
# here (not installable, or does not start).
#
# Needs (installed with apt-get when missing and running as root):
# qemu-system-x86 busybox-static cpio kmod. The kernel is the one
# linux-image-amd64 depends on, taken out of its .deb without installing it
# and cached with the initramfs under BUILD_DIR/kernel-lab/.
#
# Environment: GAZED_LAB_SMP (guest CPUs, default 2), GAZED_LAB_TIMEOUT
# (seconds for the whole guest run, default 420), GAZED_LAB_TEST_TIMEOUT
# (seconds per program, default 180).
set -uo pipefail

BUILD_DIR=$PWD
PROGRAMS=()
while [ $# -gt 0 ]; do
	case $1 in
	--build-dir) BUILD_DIR=$2; shift 2 ;;
	-h|--help) sed -n '2,/^set -uo/p' "$0" | sed 's/^# \{0,1\}//;$d'; exit 0 ;;
	*) PROGRAMS+=("$1"); shift ;;
	esac
done
SMP=${GAZED_LAB_SMP:-2}
GUEST_TIMEOUT=${GAZED_LAB_TIMEOUT:-420}
TEST_TIMEOUT=${GAZED_LAB_TEST_TIMEOUT:-180}

log() { echo "kernel-lab: $*"; }
die() { echo "kernel-lab: FAIL: $*"; exit 1; }
skip() { echo "kernel-lab: SKIP: $*"; exit 77; }
now() { date +%s.%N; }
since() { awk -v a="$1" -v b="$(now)" 'BEGIN { printf "%.1f", b - a }'; }

[ ${#PROGRAMS[@]} -gt 0 ] || die "no test program given (usage: $0 [--build-dir DIR] PROGRAM...)"
for p in "${PROGRAMS[@]}"; do
	exe=${p%% *}
	case $exe in /*) ;; *) die "test program $exe: give an absolute path" ;; esac
	[ -x "$exe" ] || die "test program $exe does not exist or is not executable"
done
BUILD_DIR=$(realpath -m "$BUILD_DIR")
case $BUILD_DIR in *[[:space:]]*) die "build dir '$BUILD_DIR' contains white space" ;; esac
LAB=$BUILD_DIR/kernel-lab
mkdir -p "$LAB" || die "cannot create $LAB"
T0=$(now)

# One lab at a time per build dir: the kernel cache is shared.
exec 9>"$LAB/lock"
flock 9 || die "cannot lock $LAB/lock"

# --- 1. tools -----------------------------------------------------------------
is_static() { [ -x "$1" ] && ! ldd "$1" >/dev/null 2>&1; }
missing_packages() {
	command -v qemu-system-x86_64 >/dev/null || echo qemu-system-x86
	is_static /bin/busybox || echo busybox-static
	command -v cpio >/dev/null || echo cpio
	command -v depmod >/dev/null && command -v modprobe >/dev/null || echo kmod
}
need=$(missing_packages | tr '\n' ' ')
if [ -n "${need// }" ]; then
	if [ "$(id -u)" -ne 0 ]; then
		log "missing packages: $need(not root, so not installing)"
	else
		log "installing: $need"
		export DEBIAN_FRONTEND=noninteractive
		# shellcheck disable=SC2086
		if ! apt-get install -y -q --no-install-recommends $need >"$LAB/apt.log" 2>&1; then
			log "apt-get install failed; apt-get update and retry"
			apt-get update -q >>"$LAB/apt.log" 2>&1
			# shellcheck disable=SC2086
			apt-get install -y -q --no-install-recommends $need >>"$LAB/apt.log" 2>&1 ||
				log "apt-get install failed again (see $LAB/apt.log)"
		fi
	fi
fi
command -v qemu-system-x86_64 >/dev/null ||
	skip "qemu-system-x86_64 is not installed and could not be installed (apt-get install qemu-system-x86)"
qemu-system-x86_64 --version >/dev/null 2>&1 || skip "qemu-system-x86_64 does not run on this machine"
need=$(missing_packages | tr '\n' ' ')
[ -z "${need// }" ] || die "missing packages: $need(apt-get install $need)"
T_TOOLS=$(since "$T0")
log "tools ready after ${T_TOOLS} s ($(qemu-system-x86_64 --version | head -1))"

# --- 2. kernel and initramfs, cached --------------------------------------------
K=$(apt-cache depends linux-image-amd64 2>/dev/null |
	sed -n 's/.*Depends: linux-image-\([0-9].*\)$/\1/p' | head -1)
[ -n "$K" ] || die "cannot tell which kernel linux-image-amd64 depends on (apt-cache depends linux-image-amd64; apt-get update?)"
KDIR=$LAB/kernel-$K
# Modules to load, in the guest, with their parameters: the 9p transport to
# reach the host's root, and the drivers under test.
MODULES="virtio_pci 9pnet_virtio 9p vivid"
VIVID_PARAMS="n_devs=1 node_types=0x1"

# The guest's PID 1 inside the initramfs.
INIT_SCRIPT='#!/bin/busybox sh
/bin/busybox --install -s /bin
export PATH=/bin
mount -t proc proc /proc; mount -t sysfs sysfs /sys; mount -t devtmpfs devtmpfs /dev
echo "LAB_INIT uptime=$(cut -d" " -f1 /proc/uptime)"
halt() { echo "LAB_FAIL $*"; echo o > /proc/sysrq-trigger; sleep 10; poweroff -f; }
while read -r module args; do
	insmod "/lib/modules/$module" $args 2>&1 | grep -v "File exists"
done < /etc/modules.load
run=$(sed -n "s/.*gazed_lab_run=\([^ ]*\).*/\1/p" /proc/cmdline)
[ -n "$run" ] || halt "no gazed_lab_run= on the kernel command line"
mkdir -p /host
mount -t 9p -o trans=virtio,version=9p2000.L,ro,msize=512000,cache=loose host /host ||
	halt "cannot mount the host root over 9p"
case $run in /tmp/*) ;; *) mount -t tmpfs tmpfs /host/tmp ;; esac
mount -t tmpfs tmpfs /host/run
mount -t proc proc /host/proc || halt "cannot mount /proc"
mount -t sysfs sysfs /host/sys || halt "cannot mount /sys"
mount --bind /dev /host/dev || halt "cannot bind /dev"
mount -t 9p -o trans=virtio,version=9p2000.L,msize=512000 out "/host$run" ||
	halt "cannot mount the output share at $run"
echo "LAB_MOUNTED uptime=$(cut -d" " -f1 /proc/uptime)"
exec switch_root /host /bin/sh "$run/guest.sh"
halt "switch_root failed"
'
STAMP=$(printf '%s\n' "$K" "$MODULES" "$VIVID_PARAMS" "$INIT_SCRIPT" | cat - /bin/busybox | sha256sum | cut -c1-16)
INITRAMFS=$KDIR/initramfs-$STAMP.cpio.gz
T1=$(now)
if [ ! -f "$KDIR/vmlinuz" ] || [ ! -f "$INITRAMFS" ]; then
	log "building kernel $K and initramfs $STAMP into $KDIR"
	rm -rf "$KDIR"; mkdir -p "$KDIR/dl" || die "cannot create $KDIR"
	(cd "$KDIR/dl" && apt-get download -q "linux-image-$K" >"$KDIR/download.log" 2>&1) ||
		die "apt-get download linux-image-$K failed (see $KDIR/download.log)"
	deb=$(ls "$KDIR"/dl/linux-image-"$K"_*.deb 2>/dev/null | head -1)
	[ -n "$deb" ] || die "no linux-image-$K .deb after apt-get download"
	KPKG=$KDIR/kpkg
	dpkg-deb -x "$deb" "$KPKG" || die "dpkg-deb -x $deb failed"
	[ -f "$KPKG/boot/vmlinuz-$K" ] || die "$deb holds no boot/vmlinuz-$K"
	depmod -b "$KPKG" "$K" 2>/dev/null || die "depmod of the extracted modules failed"

	R=$KDIR/root; mkdir -p "$R"/{bin,etc,proc,sys,dev,lib/modules} || die "cannot create $R"
	cp /bin/busybox "$R/bin/" && printf '%s' "$INIT_SCRIPT" >"$R/init" && chmod 755 "$R/init" ||
		die "cannot populate $R"
	: >"$R/etc/modules.load"
	for m in $MODULES; do
		modprobe -d "$KPKG" -S "$K" --show-depends "$m" >>"$KDIR/depends" ||
			die "module $m is not in linux-image-$K"
	done
	# In dependency order, each once.
	awk '!seen[$0]++' "$KDIR/depends" | while read -r kind path _; do
		[ "$kind" = insmod ] || continue  # "builtin NAME": nothing to load
		rel=${path#"$KPKG/lib/modules/$K/"}
		mkdir -p "$R/lib/modules/$(dirname "$rel")"
		# busybox insmod takes plain .ko files.
		case $rel in
		*.ko.xz) xz -dc "$path" >"$R/lib/modules/${rel%.xz}"; rel=${rel%.xz} ;;
		*.ko.zst) zstd -qdc "$path" >"$R/lib/modules/${rel%.zst}"; rel=${rel%.zst} ;;
		*) cp "$path" "$R/lib/modules/$rel" ;;
		esac
		params=
		[ "$(basename "$rel" .ko)" = vivid ] && params=$VIVID_PARAMS
		echo "$rel $params" >>"$R/etc/modules.load"
	done
	grep -q 'vivid.ko' "$R/etc/modules.load" || die "vivid.ko missing from the initramfs"
	(cd "$R" && find . | cpio -o -H newc --quiet | gzip -1) >"$INITRAMFS.tmp" &&
		mv "$INITRAMFS.tmp" "$INITRAMFS" || die "cannot pack the initramfs"
	cp "$KPKG/boot/vmlinuz-$K" "$KDIR/vmlinuz" || die "cannot copy vmlinuz"
	cp "$R/etc/modules.load" "$KDIR/modules.load"
	# Keep only what a warm run needs (vmlinuz, initramfs): lean on disk.
	rm -rf "$KPKG" "$R" "$KDIR/dl"
fi
T_KERNEL=$(since "$T1")
log "kernel $K and initramfs ready after ${T_KERNEL} s (modules: $(awk '{printf "%s ", $1}' "$KDIR/modules.load" | sed 's#[^ ]*/##g'))"

# --- 3. the guest run ----------------------------------------------------------
RUN=$(mktemp -d "$LAB/run.XXXXXX") || die "cannot create a run dir under $LAB"
trap 'rm -rf "$RUN"' EXIT
chmod 755 "$RUN"
mkdir -p "$RUN/tmp"
{
	echo '#!/bin/sh'
	echo "# PID 1 after switch_root into the host root (read-only)."
	echo 'export PATH=/usr/sbin:/usr/bin:/sbin:/bin'
	echo "export HOME=$RUN TMPDIR=$RUN/tmp"
	echo 'echo "LAB_GUEST uptime=$(cut -d" " -f1 /proc/uptime) kernel=$(uname -r)"'
	echo 'ls -l /dev/video* 2>&1'
	n=0
	for p in "${PROGRAMS[@]}"; do
		echo "echo \"LAB_RUN $n uptime=\$(cut -d' ' -f1 /proc/uptime) $p\""
		echo "timeout -k 5 $TEST_TIMEOUT $p >$RUN/test-$n.log 2>&1; echo \$? >$RUN/test-$n.rc"
		echo "cat $RUN/test-$n.log; echo \"LAB_RC $n \$(cat $RUN/test-$n.rc) uptime=\$(cut -d' ' -f1 /proc/uptime)\""
		n=$((n + 1))
	done
	echo 'echo "LAB_DONE uptime=$(cut -d" " -f1 /proc/uptime)"'
	echo 'sync'
	echo 'echo o > /proc/sysrq-trigger'
	echo 'sleep 30'
} >"$RUN/guest.sh"

T2=$(now)
log "booting the guest (TCG, $SMP CPUs, timeout ${GUEST_TIMEOUT} s)"
timeout -k 10 "$GUEST_TIMEOUT" qemu-system-x86_64 -accel tcg -m 1024 -smp "$SMP" \
	-nographic -no-reboot -net none \
	-kernel "$KDIR/vmlinuz" -initrd "$INITRAMFS" \
	-append "console=ttyS0 panic=-1 loglevel=4 gazed_lab_run=$RUN" \
	-fsdev local,id=hostfs,path=/,security_model=none,readonly=on,multidevs=remap \
	-device virtio-9p-pci,fsdev=hostfs,mount_tag=host \
	-fsdev local,id=outfs,path="$RUN",security_model=none \
	-device virtio-9p-pci,fsdev=outfs,mount_tag=out \
	</dev/null >"$RUN/serial.log" 2>&1
qemu_rc=$?
T_GUEST=$(since "$T2")
cp "$RUN/serial.log" "$LAB/last-serial.log"
log "guest ran ${T_GUEST} s (qemu exit $qemu_rc); serial log kept in $LAB/last-serial.log"
grep -E '^LAB_' "$RUN/serial.log" | sed 's/^/kernel-lab: guest: /'

# --- 4. results ----------------------------------------------------------------
fail=0
if [ "$qemu_rc" -eq 124 ] || [ "$qemu_rc" -eq 137 ]; then
	log "FAIL: the guest did not finish within ${GUEST_TIMEOUT} s"
	fail=1
fi
if ! grep -q '^LAB_DONE' "$RUN/serial.log"; then
	log "FAIL: the guest did not get through its tests; last serial lines:"
	tail -n 40 "$RUN/serial.log" | sed 's/^/kernel-lab:   | /'
	fail=1
fi
n=0
for p in "${PROGRAMS[@]}"; do
	echo "=== kernel-lab: $p"
	if [ ! -f "$RUN/test-$n.rc" ]; then
		log "FAIL $p: did not run in the guest"
		fail=1
	else
		cat "$RUN/test-$n.log"
		rc=$(cat "$RUN/test-$n.rc")
		if [ "$rc" = 0 ] && grep -q '^PASS' "$RUN/test-$n.log" &&
		   ! grep -q '^FAIL' "$RUN/test-$n.log"; then
			log "PASS $p"
		else
			log "FAIL $p (exit $rc)"
			fail=1
		fi
	fi
	n=$((n + 1))
done
log "timings: tools ${T_TOOLS} s, kernel+initramfs ${T_KERNEL} s, guest ${T_GUEST} s, total $(since "$T0") s"
[ "$fail" -eq 0 ] && log "PASS" || log "FAIL"
exit "$fail"
