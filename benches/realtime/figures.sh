#!/bin/sh
# swerve-bringup: what the real-time loops cost on a real SocketCAN interface (issue 15's figures).
#
#   benches/realtime/figures.sh -i IFACE [--swerve PATH] [--profile FILE] [--secs N] [--navx]
#
# Plays `swerve sim -i IFACE --profile FILE` and measures, each over N seconds (default 8):
#   * idle: the simulator's CPU (% of one core) with no client, and the frames per second on
#     the bus;
#   * under `swerve drive -i IFACE --arm` at 50 Hz and at 250 Hz (driving slowly forward and
#     turning): the simulator's and the drive loop's CPU, the loop's p99 jitter, worst period and
#     overruns (from drive's own --json report), and the frames per second.
# --navx also serves the profile's navX on a pty (`swerve sim --navx-pty`) and points the
# drive's `[gyro] port` at it (the profile's gyro must be a navX).
# CPU is utime + stime from /proc/PID/stat (USER_HZ ticks, 100 per second on Linux) over the
# elapsed time in /proc/uptime; frames are counted by candump. POSIX sh (runs in the VM's busybox
# too: `VCAN_ONLY=realtime_figures tests/vcan/run.sh`). It asserts nothing: a benchmark, whose
# figures the README's performance section records. Prints one `figure:` line per measurement.
set -u

IFACE=vcan0
SWERVE=
PROFILE=
SECS=8
NAVX=
HERE=$(cd "$(dirname "$0")" && pwd)
ROOT=$(cd "$HERE/../.." && pwd)
while [ $# -gt 0 ]; do
    case $1 in
        -i|--iface) IFACE=$2; shift 2 ;;
        --swerve) SWERVE=$2; shift 2 ;;
        --profile) PROFILE=$2; shift 2 ;;
        --secs) SECS=$2; shift 2 ;;
        --navx) NAVX=1; shift ;;
        -h|--help) sed -n '2,18p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "figures.sh: unknown argument '$1' (try --help)" >&2; exit 2 ;;
    esac
done
[ -n "$SWERVE" ] || SWERVE=$ROOT/target/release/swerve
[ -x "$SWERVE" ] || { echo "figures.sh: no swerve binary at $SWERVE (cargo build --release)" >&2; exit 2; }
if [ -z "$PROFILE" ]; then
    # The first shipped profile whose encoders are on the wire (CANcoders are in-process only).
    for p in "$ROOT"/profiles/*.toml; do
        if ! grep -Eqi '^[^#]*kind *= *"cancoder"' "$p"; then PROFILE=$p; break; fi
    done
fi
[ -f "$PROFILE" ] || { echo "figures.sh: no profile (--profile FILE)" >&2; exit 2; }
TMP=$(mktemp -d "${TMPDIR:-/tmp}/swerve-figures.XXXXXX")
SIM=
cleanup() {
    [ -n "$SIM" ] && kill -TERM "$SIM" 2>/dev/null
    rm -rf "$TMP"
}
trap cleanup EXIT
trap 'exit 130' INT TERM

# ticks PID: utime + stime of PID so far, in USER_HZ ticks (fields 14 and 15 of /proc/PID/stat,
# counted after the command name, which may hold blanks, in parentheses).
ticks() {
    sed 's/.*) //' "/proc/$1/stat" 2>/dev/null | awk '{ print $12 + $13 }'
}
uptime_s() { cut -d ' ' -f 1 /proc/uptime; }

# measure NAME PID...: CPU % of each PID and frames/s on IFACE over SECS; sets CPU_1, CPU_2 and FPS.
measure() {
    t0=$(uptime_s)
    a1=$(ticks "$2"); a2=${3:+$(ticks "$3")}
    timeout -s INT "$SECS" candump -L "$IFACE" >"$TMP/frames" 2>/dev/null
    t1=$(uptime_s)
    b1=$(ticks "$2"); b2=${3:+$(ticks "$3")}
    n=$(grep -c " $IFACE " "$TMP/frames")
    CPU_1=$(awk -v a="$a1" -v b="$b1" -v t0="$t0" -v t1="$t1" 'BEGIN { printf "%.1f", (b - a) / (t1 - t0) }')
    CPU_2=
    [ -n "${3:-}" ] && CPU_2=$(awk -v a="$a2" -v b="$b2" -v t0="$t0" -v t1="$t1" 'BEGIN { printf "%.1f", (b - a) / (t1 - t0) }')
    FPS=$(awk -v n="$n" -v t0="$t0" -v t1="$t1" 'BEGIN { printf "%.0f", n / (t1 - t0) }')
}

drive_profile=$PROFILE
sim_args=
if [ -n "$NAVX" ]; then
    link=$TMP/navx
    drive_profile=$TMP/profile.toml
    awk -v link="$link" '{ print } /^kind *= *"navx"/ { print "port = \"" link "\"" }' "$PROFILE" >"$drive_profile"
    grep -q "^port = \"$link\"" "$drive_profile" || { echo "figures.sh: $PROFILE's gyro is not a navX" >&2; exit 2; }
    sim_args="--navx-pty $link"
fi
# shellcheck disable=SC2086
"$SWERVE" sim -i "$IFACE" --profile "$PROFILE" --quiet $sim_args >"$TMP/sim.log" 2>&1 &
SIM=$!
sleep 2
kill -0 "$SIM" 2>/dev/null || { cat "$TMP/sim.log"; echo "figures.sh: swerve sim exited" >&2; exit 1; }
echo "figures: $(uname -r), $(grep -c ^processor /proc/cpuinfo) CPUs, profile $(basename "$PROFILE")${NAVX:+, navX on a pty}, ${SECS} s each"
measure idle "$SIM"
echo "figure: sim idle: sim ${CPU_1} % of a core; ${FPS} frames/s"

json_num() { tr -d ' \n' <"$1" | sed -n "s/.*\"$2\":\([-0-9.eE+]*\).*/\1/p" | head -n 1; }
for rate in 50 250; do
    total=$(awk -v s="$SECS" 'BEGIN { print s + 4 }')
    printf '1.0 drive 0.3 0 0.3\n%s stop\n%s quit\n' "$(awk -v t="$total" 'BEGIN { print t - 0.5 }')" "$total" >"$TMP/script"
    "$SWERVE" drive -i "$IFACE" --profile "$drive_profile" --arm --rate "$rate" --script "$TMP/script" \
        --json >"$TMP/drive.json" 2>"$TMP/drive.err" &
    drv=$!
    # Arming configures the SPARKs first (well under 2 s); measure the loop itself.
    sleep 2.5
    measure "$rate" "$SIM" "$drv"
    wait "$drv"
    rc=$?
    if [ $rc -ne 0 ]; then
        echo "figure: drive $rate Hz: exited $rc: $(tail -n 3 "$TMP/drive.err" | tr '\n' ' ')"
        continue
    fi
    echo "figure: drive $rate Hz: sim ${CPU_1} % of a core, drive ${CPU_2} %; p99 jitter $(json_num "$TMP/drive.json" p99_jitter_ms) ms, worst period $(json_num "$TMP/drive.json" max_period_ms) ms, $(json_num "$TMP/drive.json" overruns) overruns; ${FPS} frames/s"
done
