#!/usr/bin/env bash
# swerve-bringup: run the SocketCAN suite (tests/vcan/guest-tests.sh) on a real vcan interface
# inside a small qemu VM, for hosts whose kernel has no CAN support (CI's included).
#
#   tests/vcan/run.sh
#
# Builds, cached under tests/vcan/build/: Debian's kernel (the linux-image-*-amd64 package that
# linux-image-amd64 depends on, unpacked with dpkg-deb, never installed) and an initramfs with
# busybox, the CAN modules, iproute2's ip and tc, can-utils, target/release/swerve (built with
# `cargo build --release`) and the tests/can_socketcan.rs executable (debug profile, built with
# `cargo test --no-run`, which CI's `cargo test` has done already, so that costs nothing there).
# Boots it under TCG, which brings up vcan0 and runs the suite; the results and the candump
# capture come back over a second serial port. Prints a PASS/FAIL/SKIP line per test and
# `vcan: N passed, N failed, N skipped`; exits 0 only if the VM ran the suite to the end and no
# test failed (under CI, where every test must run, a skipped test counts as failed).
#
# Environment: VCAN_TIMEOUT (seconds for the whole VM run, default 900), SWERVE_BIN (use this
# binary instead of building target/release/swerve), SWERVE_SOCKETCAN_TESTS (use this
# can_socketcan test executable instead of building one), VCAN_ONLY (comma-separated test names),
# VCAN_TEST_TIMEOUT (seconds per test, default 240), SWERVE_VCAN_PROFILE (the profile to simulate),
# VCAN_ICOUNT (qemu's -icount setting, default shift=0,sleep=off,align=off; off for none) and
# VCAN_SMP (vCPUs: 1 with -icount, else 2), VCAN_FIGURES_SECS (seconds per figure of
# realtime_figures, default 8), VCAN_BUILD (the cache and output directory, default
# tests/vcan/build: give each of two runs at once its own).
# Needs: qemu-system-x86 busybox-static cpio can-utils iproute2, and apt (to fetch the kernel).
set -euo pipefail
# The whole script is one compound command, so bash reads all of it before running any: editing
# this file while a run is under way (it takes minutes) cannot change what that run executes.
{

HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
BUILD=${VCAN_BUILD:-$HERE/build}
TIMEOUT=${VCAN_TIMEOUT:-900}
t0=$SECONDS

die() {
    echo "vcan: $*" >&2
    echo "vcan: 0 passed, 1 failed"
    exit 1
}

# --- host tools -------------------------------------------------------------------------------
missing=()
for tool in qemu-system-x86_64 busybox cpio candump cansend cangen ip tc ldd base64 dpkg-deb \
    apt-get apt-cache timeout; do
    command -v "$tool" >/dev/null || missing+=("$tool")
done
if [ ${#missing[@]} -gt 0 ]; then
    die "missing tools: ${missing[*]} (apt-get install qemu-system-x86 busybox-static cpio can-utils iproute2)"
fi
BUSYBOX=$(command -v busybox)
if ldd "$BUSYBOX" >/dev/null 2>&1; then
    die "$BUSYBOX is dynamically linked; the VM needs Debian's busybox-static"
fi

# --- kernel and CAN modules (cached per kernel package version) -------------------------------
KMODS=(kernel/net/can/can.ko kernel/net/can/can-raw.ko kernel/drivers/net/can/dev/can-dev.ko
    kernel/drivers/net/can/vcan.ko)
kpkg=$(apt-cache depends linux-image-amd64 2>/dev/null |
    sed -n 's/^ *Depends: \(linux-image-[0-9][^ ]*-amd64\)$/\1/p' | head -n 1 || true)
kdir=
if [ -n "$kpkg" ]; then
    kdir=$BUILD/kernel/$kpkg
elif [ -d "$BUILD/kernel" ]; then
    # no package lists (apt-get update not run): use a kernel unpacked before, if any
    kdir=$(find "$BUILD/kernel" -mindepth 1 -maxdepth 1 -type d | sort | tail -n 1)
fi
[ -n "$kdir" ] || die "apt-cache cannot resolve linux-image-amd64 (run apt-get update first)"
if [ ! -f "$kdir/ok" ]; then
    echo "== vcan: fetching $kpkg (unpacked into $kdir, not installed)"
    rm -rf "$kdir" "$BUILD/dl"
    mkdir -p "$kdir" "$BUILD/dl"
    (cd "$BUILD/dl" && apt-get download -q -o APT::Sandbox::User=root "$kpkg" >/dev/null) ||
        die "apt-get download $kpkg failed"
    deb=$(ls "$BUILD/dl"/*.deb)
    patterns=('./boot/vmlinuz-*')
    for m in "${KMODS[@]}"; do patterns+=("./lib/modules/*/$m"); done
    dpkg-deb --fsys-tarfile "$deb" | tar -x -C "$kdir" --wildcards "${patterns[@]}" ||
        die "unpacking $deb failed"
    rm -rf "$BUILD/dl"
    touch "$kdir/ok"
fi
vmlinuz=$(ls "$kdir"/boot/vmlinuz-* | head -n 1)
kver=${vmlinuz##*/vmlinuz-}
echo "== vcan: kernel $kver ($(basename "$kdir"))"

# --- the release binary ---------------------------------------------------------------------
if [ -n "${SWERVE_BIN:-}" ]; then
    swerve=$SWERVE_BIN
else
    echo "== vcan: cargo build --release"
    tb=$SECONDS
    (cd "$ROOT" && cargo build --release --locked --bin swerve) || die "cargo build --release failed"
    echo "   built in $((SECONDS - tb)) s"
    swerve=$ROOT/target/release/swerve
fi
[ -x "$swerve" ] || die "no swerve binary at $swerve"

# --- the SocketCanBus tests (tests/can_socketcan.rs), built on the host -------------------------
# The debug profile: CI's `cargo test` has built this executable already, so this is a no-op there
# (a release test build would recompile the dependency graph with dev-dependencies' features).
if [ -n "${SWERVE_SOCKETCAN_TESTS:-}" ]; then
    socketcan_tests=$SWERVE_SOCKETCAN_TESTS
else
    echo "== vcan: cargo test --no-run --test can_socketcan"
    tb=$SECONDS
    socketcan_tests=$(cd "$ROOT" && cargo test --locked --no-run --test can_socketcan \
        --message-format=json | grep '"name":"can_socketcan"' |
        grep -o '"executable":"[^"]*"' | tail -n 1 | cut -d '"' -f 4) ||
        die "cargo test --no-run --test can_socketcan failed"
    echo "   built in $((SECONDS - tb)) s: $socketcan_tests"
fi
[ -x "$socketcan_tests" ] || die "no can_socketcan test executable at '$socketcan_tests'"

# --- initramfs --------------------------------------------------------------------------------
rootfs=$BUILD/rootfs
rm -rf "$rootfs"
mkdir -p "$rootfs"/{bin,sbin,usr/bin,usr/sbin,usr/local/bin,modules,proc,sys,dev,tmp,root,swerve/tests/vcan}

# copy_bin FILE DEST: the executable and every shared library ldd names, plus the loader.
copy_bin() {
    cp -L "$1" "$rootfs$2"
    local lib
    for lib in $(ldd "$1" 2>/dev/null | grep -o '/[^ ]*'); do
        if [ ! -e "$rootfs$lib" ]; then
            mkdir -p "$rootfs$(dirname "$lib")"
            cp -L "$lib" "$rootfs$lib"
        fi
    done
}
cp "$BUSYBOX" "$rootfs/bin/busybox"
copy_bin "$(command -v ip)" /usr/sbin/ip
copy_bin "$(command -v tc)" /usr/sbin/tc
for tool in candump cansend cangen; do copy_bin "$(command -v "$tool")" "/usr/bin/$tool"; done
copy_bin "$swerve" /usr/local/bin/swerve
copy_bin "$socketcan_tests" /usr/local/bin/can_socketcan-tests
# debug info is most of a debug test executable and the VM needs none of it
if command -v strip >/dev/null; then strip --strip-debug "$rootfs/usr/local/bin/can_socketcan-tests"; fi
for m in "${KMODS[@]}"; do cp "$kdir/lib/modules/$kver/$m" "$rootfs/modules/"; done
cp "$HERE/init" "$rootfs/init"
cp "$HERE/guest-tests.sh" "$rootfs/swerve/tests/vcan/"
cp "$ROOT/Cargo.toml" "$rootfs/swerve/"
[ -d "$ROOT/profiles" ] && cp -r "$ROOT/profiles" "$rootfs/swerve/"
[ -d "$ROOT/tests/scenarios" ] && cp -r "$ROOT/tests/scenarios" "$rootfs/swerve/tests/"
mkdir -p "$rootfs/swerve/benches"
cp -r "$ROOT/benches/realtime" "$rootfs/swerve/benches/"
# settings for the guest, sourced by /init
only=${VCAN_ONLY:-}
case $only in *[!a-z0-9_,]*) die "VCAN_ONLY='$only': test names are a-z, 0-9, _ and commas" ;; esac
test_timeout=${VCAN_TEST_TIMEOUT:-240}
case $test_timeout in ''|*[!0-9]*) die "VCAN_TEST_TIMEOUT='$test_timeout' is not a whole number of seconds" ;; esac
{
    echo "VCAN_ONLY=$only"
    echo "export VCAN_TEST_TIMEOUT=$test_timeout"
    if [ -n "${VCAN_FIGURES_SECS:-}" ]; then
        case $VCAN_FIGURES_SECS in *[!0-9]*) die "VCAN_FIGURES_SECS='$VCAN_FIGURES_SECS' is not a whole number of seconds" ;; esac
        echo "export VCAN_FIGURES_SECS=$VCAN_FIGURES_SECS"
    fi
    if [ -n "${SWERVE_VCAN_PROFILE:-}" ]; then
        [ -f "$SWERVE_VCAN_PROFILE" ] || die "SWERVE_VCAN_PROFILE=$SWERVE_VCAN_PROFILE does not exist"
        cp "$SWERVE_VCAN_PROFILE" "$rootfs/swerve/vcan-profile.toml"
        echo "export SWERVE_VCAN_PROFILE=/swerve/vcan-profile.toml"
    fi
} >"$rootfs/swerve/vcan-env"
chmod +x "$rootfs/init" "$rootfs/swerve/tests/vcan/guest-tests.sh"
initrd=$BUILD/initramfs.cpio
(cd "$rootfs" && find . -print0 | cpio --null -o -H newc --quiet) >"$initrd"
echo "== vcan: initramfs $(($(stat -c %s "$initrd") / 1024 / 1024)) MiB"

# --- boot -------------------------------------------------------------------------------------
out=$BUILD/out
rm -rf "$out"
mkdir -p "$out"
serial=$BUILD/results.serial
rm -f "$serial"
# Guest time from executed instructions (qemu's -icount), so the guest keeps its own time
# whatever the host does: plain TCG runs the guest's clocks on the host's, and a host busy with
# other work deschedules qemu for tens of milliseconds, which the guest sees as its processes
# stalling (a control loop missing its 60 ms limit, a SPARK's heartbeat going stale). With
# `shift=0` every guest instruction takes 1 ns of guest time (a 1 GIPS processor, whatever the
# host's speed or load); `sleep=off` jumps an idle guest's clock to its next timer at once instead
# of sleeping in host time, so a descheduled qemu is invisible to the guest even while it idles,
# and idle time costs no wall time. -icount runs the vCPUs in one thread in turns (100 ms turns
# while both are busy), so it gets one vCPU. `VCAN_ICOUNT=off` boots plain TCG on 2 vCPUs (guest
# time = host time), `VCAN_ICOUNT=shift=N,...` another setting; `VCAN_SMP` the vCPU count.
icount=${VCAN_ICOUNT:-shift=0,sleep=off,align=off}
case $icount in *[!a-z0-9=,]*) die "VCAN_ICOUNT='$icount': qemu -icount suboptions (a-z, 0-9, =, commas) or off" ;; esac
if [ "$icount" = off ]; then
    smp=${VCAN_SMP:-2}
    clock_args=()
else
    smp=${VCAN_SMP:-1}
    clock_args=(-icount "$icount")
fi
case $smp in ''|*[!0-9]*) die "VCAN_SMP='$smp' is not a whole number" ;; esac
# tsc=reliable: keep the TSC as the clocksource (read in user space through the vDSO). Without it
# the kernel finds the emulated TSCs unsynchronized and falls back to the HPET, whose every read
# is an emulated device access: each clock_gettime becomes a system call and an MMIO exit.
append="console=ttyS0 quiet loglevel=3 panic=-1 tsc=reliable"
echo "== vcan: booting qemu (TCG, -icount ${icount}, ${smp} vCPU, limit ${TIMEOUT} s)"
tv=$SECONDS
set +e
timeout "$TIMEOUT" qemu-system-x86_64 -accel tcg -cpu max -smp "$smp" "${clock_args[@]}" -m 1024 \
    -nodefaults -no-user-config -display none -monitor none -no-reboot \
    -serial stdio -serial "file:$serial" \
    -kernel "$vmlinuz" -initrd "$initrd" -append "$append" </dev/null |
    sed -u 's/\r$//' | tee "$out/console.log" | sed -u 's/^/  vm| /'
qemu_rc=${PIPESTATUS[0]}
set -e
vm_secs=$((SECONDS - tv))
echo "== vcan: VM ran ${vm_secs} s (qemu exit $qemu_rc)"
# vm_failed WHY: the VM did not bring its results back; count what the console shows as done,
# plus one failure for the run itself.
vm_failed() {
    echo "vcan: $1 (console: $out/console.log)" >&2
    local p f
    p=$(grep -c '^PASS  ' "$out/console.log" || true)
    f=$(grep -c '^FAIL  ' "$out/console.log" || true)
    echo "vcan: $p passed, $((f + 1)) failed"
    exit 1
}
[ "$qemu_rc" -ne 124 ] || vm_failed "the VM did not finish within ${TIMEOUT} s"
[ "$qemu_rc" -eq 0 ] || vm_failed "qemu exited $qemu_rc"

# --- results ----------------------------------------------------------------------------------
[ -f "$serial" ] || vm_failed "the VM sent no results"
tr -d '\r' <"$serial" >"$serial.txt"
grep -qx '==VCAN-RESULTS-BEGIN==' "$serial.txt" || vm_failed "the VM sent no results"
grep -qx '==VCAN-RESULTS-END==' "$serial.txt" || vm_failed "the VM's results were cut short"
sed -n '/^==VCAN-RESULTS-BEGIN==$/,/^==VCAN-RESULTS-END==$/p' "$serial.txt" | sed '1d;$d' |
    base64 -d | tar -xz -C "$out" || vm_failed "the VM's results do not decode"
[ -f "$out/results.txt" ] || vm_failed "the VM's results have no results.txt"

echo "== vcan: results (logs in $out/logs, capture in $out/capture.log)"
passed=0 failed=0 skipped=0
while IFS=$'\t' read -r name status secs detail; do
    printf '%-4s  %-26s %6ss  %s\n' "$status" "$name" "$secs" "$detail"
    case $status in
        PASS) passed=$((passed + 1)) ;;
        SKIP) skipped=$((skipped + 1)) ;;
        *) failed=$((failed + 1)); sed 's/^/      | /' "$out/logs/$name.log" | tail -n 40 ;;
    esac
done <"$out/results.txt"
frames=$(grep -c ' vcan0 ' "$out/capture.log" || true)
drops=$(cat "$out/capture.drops" 2>/dev/null || echo 0)
echo "   capture: $frames frames on vcan0, $drops dropped by the capture ($out/capture.log, candump log format)"
guest_secs=$(sed -n 's/^vm: suite exited .*, up \([0-9.]*\) s,.*/\1/p' "$out/console.log" | tail -n 1)
guest_busy=$(sed -n 's/^vm: suite exited .*, CPU \([0-9]*\) % busy$/\1/p' "$out/console.log" | tail -n 1)
echo "   wall time: $((SECONDS - t0)) s in all, VM $vm_secs s (the guest's own clock: ${guest_secs:-?} s, ${guest_busy:-?} % busy)"
if [ $((passed + failed)) -eq 0 ]; then
    echo "vcan: no test ran"
    failed=1
fi
# Every subcommand the suite tests exists now, so under CI a skip means something went missing
# (a subcommand, a scenario, the can_socketcan executable): count it as a failure there.
if [ -n "${CI:-}" ] && [ "$skipped" -gt 0 ]; then
    echo "vcan: $skipped test(s) skipped under CI, where every test must run"
    failed=$((failed + skipped))
fi
echo "vcan: $passed passed, $failed failed, $skipped skipped"
[ "$failed" -eq 0 ]
exit
}
