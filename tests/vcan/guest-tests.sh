#!/bin/sh
# swerve-bringup: the SocketCAN test suite. It runs inside the qemu VM that tests/vcan/run.sh boots,
# or directly on any Linux machine whose kernel has vcan (see tests/vcan/README.md):
#
#   tests/vcan/guest-tests.sh [-i IFACE] [--swerve PATH] [--socketcan-tests PATH] [--out DIR]
#                             [--only NAME[,NAME...]] [--brief]
#   tests/vcan/guest-tests.sh --list
#
# POSIX sh only (the VM has busybox ash, no bash). Every test is a function `t_NAME` listed in TESTS
# below; it runs in its own process under a timeout with its output in OUT/logs/NAME.log, and
# returns 0 (pass), 1 (fail) or calls `skip "reason"` (returns 77). A test for a subcommand that
# does not exist yet skips and says so (`need_cmd sim`). The whole session's traffic on IFACE is
# captured with candump in log format (the same format as `candump -l`) to OUT/capture.log.
#
# OUT/results.txt gets one line per test: NAME<TAB>PASS|FAIL|SKIP<TAB>seconds<TAB>detail.
# Exit status: 0 when nothing failed, 1 when a test failed, 2 on a usage error.

# The tests, in the order they run. Add a test: write `t_name()` below and list it here.
TESTS="vcan_interface_up cansend_candump_roundtrip cangen_burst socketcan_bus swerve_version swerve_help \
dump_decodes_cansend sim_traffic dump_live dump_log configure probe probe_finds_faults offsets step \
step_finds_fault check check_finds_fault check_finds_swapped_corners check_fix_round_trip drive \
doctor_vcan doctor_not_can doctor_fixes navx_pty navx_pty_motion"
# Tests that run only when --only (VCAN_ONLY) names them: each says why it is not in the suite.
# realtime_figures: a benchmark (benches/realtime/figures.sh), not a test; it asserts nothing.
OPT_IN_TESTS="realtime_figures"

# Seconds one test may take before it is killed and counted as failed.
TEST_TIMEOUT=${VCAN_TEST_TIMEOUT:-240}

SELF=$0
ROOT=$(cd "$(dirname "$0")/../.." && pwd)
IFACE=vcan0
SWERVE=
SOCKETCAN_TESTS=
OUT=
ONLY=
BRIEF=
RUN_ONE=

usage() {
    sed -n '2,16p' "$SELF" | sed 's/^# \{0,1\}//'
}

while [ $# -gt 0 ]; do
    case $1 in
        -i|--iface) IFACE=$2; shift 2 ;;
        --swerve) SWERVE=$2; shift 2 ;;
        --socketcan-tests) SOCKETCAN_TESTS=$2; shift 2 ;;
        --out) OUT=$2; shift 2 ;;
        --only) ONLY=$2; shift 2 ;;
        --brief) BRIEF=1; shift ;;          # no log excerpts for failed tests (run.sh shows them)
        --run-one) RUN_ONE=$2; shift 2 ;;   # internal: run one test in this process
        --list) echo "$TESTS" | tr ' ' '\n'; exit 0 ;;
        -h|--help) usage; exit 0 ;;
        *) echo "guest-tests.sh: unknown argument '$1' (try --help)" >&2; exit 2 ;;
    esac
done

if [ -z "$SWERVE" ]; then
    if [ -x "$ROOT/target/release/swerve" ]; then
        SWERVE=$ROOT/target/release/swerve
    else
        SWERVE=$(command -v swerve || true)
    fi
fi
if [ -z "$SWERVE" ] || [ ! -x "$SWERVE" ]; then
    echo "guest-tests.sh: no swerve binary (build it with 'cargo build --release' or pass --swerve PATH)" >&2
    exit 2
fi
# iproute2's ip, not busybox's applet (busybox ash runs its own applets before PATH)
IP=ip
for p in /usr/sbin/ip /sbin/ip /usr/bin/ip /bin/ip; do
    if [ -x "$p" ] && [ ! -L "$p" ]; then IP=$p; break; fi
done
for tool in candump cansend cangen timeout setsid; do
    command -v "$tool" >/dev/null 2>&1 || { echo "guest-tests.sh: no '$tool' (install can-utils)" >&2; exit 2; }
done
[ -n "$OUT" ] || OUT=$(mktemp -d "${TMPDIR:-/tmp}/swerve-vcan.XXXXXX")
mkdir -p "$OUT/logs" || exit 2

# ---------------------------------------------------------------------------------------------
# Helpers for tests

# skip REASON: mark the current test skipped, with the reason printed in the summary.
skip() {
    printf '%s\n' "$*" >"$OUT/logs/$CURRENT.skip"
    exit 77
}

# fail MESSAGE: end the current test as failed; MESSAGE becomes the summary's detail.
fail() {
    printf '%s\n' "$*" >"$OUT/logs/$CURRENT.detail"
    echo "FAIL: $*"
    exit 1
}

# note MESSAGE: a detail for the summary of a passing test.
note() {
    printf '%s\n' "$*" >"$OUT/logs/$CURRENT.detail"
    echo "$*"
}

# need_cmd NAME...: skip unless swerve has each subcommand (`swerve help NAME` succeeds).
need_cmd() {
    missing=
    for c in "$@"; do
        "$SWERVE" help "$c" >/dev/null 2>&1 || missing="${missing:+$missing, }'$c'"
    done
    [ -z "$missing" ] || skip "swerve has no subcommand $missing yet"
}

# The profile the simulator plays and the bring-up commands read. CANcoders are simulated
# in-process only (their wire protocol is not public), so over a real bus we need a profile whose
# absolute encoders are on the wire: the first shipped profile with no `kind = "cancoder"`,
# unless SWERVE_VCAN_PROFILE names one.
need_profile() {
    if [ -n "${SWERVE_VCAN_PROFILE:-}" ]; then
        PROFILE=$SWERVE_VCAN_PROFILE
        [ -f "$PROFILE" ] || fail "SWERVE_VCAN_PROFILE=$PROFILE does not exist"
        return 0
    fi
    for p in "$ROOT"/profiles/*.toml; do
        [ -f "$p" ] || continue
        if ! grep -Eqi '^[^#]*kind *= *"cancoder"' "$p"; then
            PROFILE=$p
            return 0
        fi
    done
    skip "no profile under profiles/ with on-the-wire encoders (set SWERVE_VCAN_PROFILE)"
}

# need_scenario FAULT_KIND: SCENARIO becomes the first tests/scenarios/*.toml with that fault kind.
need_scenario() {
    for s in "$ROOT"/tests/scenarios/*.toml; do
        [ -f "$s" ] || continue
        if grep -Eq "kind *= *\"$1\"" "$s"; then
            SCENARIO=$s
            return 0
        fi
    done
    skip "no scenario under tests/scenarios/ with a '$1' fault"
}

# scenario_file NAME: SCENARIO becomes tests/scenarios/NAME.toml; skips if there is none.
scenario_file() {
    SCENARIO=$ROOT/tests/scenarios/$1.toml
    [ -f "$SCENARIO" ] || skip "no scenario tests/scenarios/$1.toml"
}

# motion OUT ERR ARGS...: `swerve ARGS >OUT 2>ERR` for a command that moves the simulated wheels;
# sets rc. It runs once: a run that stalls, or that the simulator could not keep up with, fails
# the test like any other failure. When the exit status is not MOTION_EXPECT (default 0), it says
# whether the control loop stalled or the simulator fell behind real time, to tell a slow machine
# from a wrong result in the log.
motion() {
    m_out=$1; m_err=$2; shift 2
    m_sim=$OUT/logs/$CURRENT.sim.log
    m_expect=${MOTION_EXPECT:-0}
    m_lag0=$(grep -c 'behind real time' "$m_sim" 2>/dev/null || true)
    "$SWERVE" "$@" >"$m_out" 2>"$m_err"
    rc=$?
    m_lag1=$(grep -c 'behind real time' "$m_sim" 2>/dev/null || true)
    if [ $rc -ne "$m_expect" ]; then
        grep -h 'stalled' "$m_out" "$m_err" | head -n 3 | sed 's/^/--- control loop: /'
        [ "${m_lag1:-0}" != "${m_lag0:-0}" ] && echo "--- the simulator fell behind real time during the run:" &&
            grep 'behind real time' "$m_sim" | tail -n 3
    fi
}

SIM_PID=
# start_sim [ARGS...]: `swerve sim -i IFACE --profile PROFILE ARGS` in the background; waits until
# its first frame is on the bus (or fails after 10 s).
start_sim() {
    candump -n 1 -T 10000 "$IFACE" >"$OUT/logs/$CURRENT.simfirst" 2>&1 &
    first=$!
    sleep 0.5
    "$SWERVE" sim -i "$IFACE" --profile "$PROFILE" "$@" >"$OUT/logs/$CURRENT.sim.log" 2>&1 &
    SIM_PID=$!
    wait "$first"
    if ! [ -s "$OUT/logs/$CURRENT.simfirst" ]; then
        echo "--- swerve sim's output:"
        cat "$OUT/logs/$CURRENT.sim.log"
        fail "swerve sim sent no frame on $IFACE within 10 s"
    fi
    if ! kill -0 "$SIM_PID" 2>/dev/null; then
        cat "$OUT/logs/$CURRENT.sim.log"
        fail "swerve sim exited right after starting"
    fi
}

# stop_sim: stop the simulator with SIGTERM, as a CI script's `kill` does (a non-interactive shell
# starts background jobs with SIGINT ignored, so SIGINT would not be a fair test); fails the test
# if it does not stop within 5 s.
stop_sim() {
    [ -n "$SIM_PID" ] || return 0
    kill -TERM "$SIM_PID" 2>/dev/null
    i=0
    while kill -0 "$SIM_PID" 2>/dev/null; do
        i=$((i + 1))
        if [ $i -gt 50 ]; then
            kill -KILL "$SIM_PID" 2>/dev/null
            SIM_PID=
            fail "swerve sim did not stop within 5 s of SIGTERM"
        fi
        sleep 0.1
    done
    wait "$SIM_PID"
    sim_rc=$?
    SIM_PID=
    echo "--- swerve sim's output (exit $sim_rc):"
    cat "$OUT/logs/$CURRENT.sim.log"
}

cleanup() {
    [ -n "$SIM_PID" ] && kill -KILL "$SIM_PID" 2>/dev/null
    SIM_PID=
}

# strip_time FILE: candump log lines without their "(seconds) " timestamp.
strip_time() {
    sed 's/^([0-9.]*) //' "$1"
}

# json_flat FILE: the file with all blanks removed, so JSON can be grepped whatever its layout.
json_flat() {
    tr -d ' \t\n\r' <"$1"
}

# ---------------------------------------------------------------------------------------------
# The tests

t_vcan_interface_up() {
    "$IP" -details link show "$IFACE" >"$OUT/logs/$CURRENT.link" 2>&1
    rc=$?
    cat "$OUT/logs/$CURRENT.link"
    [ $rc -eq 0 ] || fail "$IFACE does not exist (sudo modprobe vcan; sudo ip link add dev $IFACE type vcan; sudo ip link set $IFACE up)"
    grep -q 'vcan' "$OUT/logs/$CURRENT.link" || fail "$IFACE is not a vcan interface"
    grep -q '<[^>]*UP' "$OUT/logs/$CURRENT.link" || fail "$IFACE is not up"
}

# Standard, extended and remote frames go out with cansend and come back in candump's log format.
t_cansend_candump_roundtrip() {
    rx=$OUT/logs/$CURRENT.rx
    candump -L -n 4 -T 5000 "$IFACE" >"$rx" 2>&1 &
    pid=$!
    sleep 1
    cansend "$IFACE" 123#DEADBEEF || fail "cansend of a standard frame failed"
    cansend "$IFACE" 1F334455#1122334455667788 || fail "cansend of an extended frame failed"
    cansend "$IFACE" 02051841#R || fail "cansend of a remote frame failed"
    cansend "$IFACE" 7FF# || fail "cansend of an empty frame failed"
    wait $pid
    cat "$rx"
    expected="$IFACE 123#DEADBEEF
$IFACE 1F334455#1122334455667788
$IFACE 02051841#R
$IFACE 7FF#"
    got=$(strip_time "$rx")
    [ "$got" = "$expected" ] || fail "candump saw '$got', expected the 4 frames sent"
    grep -Eq '^\([0-9]+\.[0-9]{6}\) ' "$rx" || fail "candump's log lines have no (seconds.micros) timestamp"
}

# 500 frames at 1 ms spacing arrive complete and in order (payload counts up).
t_cangen_burst() {
    rx=$OUT/logs/$CURRENT.rx
    candump -L -n 500 -T 10000 "$IFACE" >"$rx" 2>&1 &
    pid=$!
    sleep 1
    cangen "$IFACE" -g 1 -n 500 -I 555 -L 1 -D i -p 100 || fail "cangen failed"
    wait $pid
    n=$(grep -c " $IFACE 555#" "$rx")
    [ "$n" -eq 500 ] || fail "candump received $n of 500 frames"
    # payload mode i: one byte counting 00, 01, ... FF, 00, ...
    bad=$(strip_time "$rx" | awk -v want=0 '{ split($2, a, "#"); b = sprintf("%02X", want % 256);
        if (a[2] != b) { print NR ": " $0 " (expected " b ")"; exit } want++ }')
    [ -z "$bad" ] || fail "frame out of order: $bad"
    note "500/500 frames in order"
}

# SocketCanBus (src/can/socketcan.rs) against this kernel: the tests/can_socketcan.rs executable,
# built on the host (`cargo test --no-run --test can_socketcan` prints its path), with its
# #[ignore]d vcan tests included. As root it also gets SWERVE_VCAN_ADMIN=1, for the tests that
# create, take down, delete and re-queue an interface of their own. It fails unless every test
# passed, at least one ran, and (as root) none printed SKIPPED.
t_socketcan_bus() {
    [ -n "$SOCKETCAN_TESTS" ] || skip "no can_socketcan test executable (build it with \
'cargo test --no-run --test can_socketcan', which prints its path; pass --socketcan-tests PATH)"
    [ -x "$SOCKETCAN_TESTS" ] || fail "$SOCKETCAN_TESTS is not an executable"
    txt=$OUT/logs/$CURRENT.txt
    if [ "$(id -u)" = 0 ]; then
        env SWERVE_VCAN="$IFACE" SWERVE_VCAN_ADMIN=1 "$SOCKETCAN_TESTS" --include-ignored \
            --test-threads=1 --nocapture >"$txt" 2>&1
    else
        env -u SWERVE_VCAN_ADMIN SWERVE_VCAN="$IFACE" "$SOCKETCAN_TESTS" --include-ignored \
            --test-threads=1 --nocapture >"$txt" 2>&1
    fi
    rc=$?
    cat "$txt"
    summary=$(grep '^test result: ' "$txt" | tail -n 1)
    [ -n "$summary" ] || fail "the test executable exited $rc without a 'test result:' line"
    count() { echo "$summary" | sed -n "s/.* \([0-9][0-9]*\) $1.*/\1/p"; }
    passed=$(count passed) failed=$(count failed) ignored=$(count ignored)
    [ $rc -eq 0 ] || fail "$summary (exit $rc); failed: $(sed -n "s/^thread '\([^']*\)'.* panicked.*/\1/p" "$txt" | tr '\n' ' ')"
    [ "${failed:-1}" -eq 0 ] || fail "$summary"
    [ "${passed:-0}" -gt 0 ] || fail "no test ran: $summary"
    [ "${ignored:-1}" -eq 0 ] || fail "$ignored tests were left out: $summary"
    skipped=$(grep -c 'SKIPPED' "$txt")
    if [ "$(id -u)" = 0 ] && [ "$skipped" -gt 0 ]; then
        fail "$skipped tests skipped themselves as root: $(grep 'SKIPPED' "$txt" | head -n 3 | tr '\n' ' ')"
    fi
    extra=
    [ "$skipped" -gt 0 ] && extra=", $skipped skipped themselves (not root: no SWERVE_VCAN_ADMIN)"
    note "$passed tests passed$extra"
}

# The release binary runs here, and it is the build of this tree (version from Cargo.toml).
t_swerve_version() {
    out=$("$SWERVE" --version 2>&1)
    rc=$?
    echo "$out"
    [ $rc -eq 0 ] || fail "swerve --version exited $rc"
    if [ -f "$ROOT/Cargo.toml" ]; then
        want=$(sed -n 's/^version *= *"\(.*\)"/\1/p' "$ROOT/Cargo.toml" | head -n 1)
        [ "$out" = "swerve $want" ] || fail "swerve --version printed '$out', expected 'swerve $want'"
    else
        echo "$out" | grep -Eq '^swerve [0-9]+\.[0-9]+\.[0-9]+' || fail "unexpected version line '$out'"
    fi
    note "$out"
}

t_swerve_help() {
    out=$("$SWERVE" --help 2>&1)
    rc=$?
    echo "$out"
    [ $rc -eq 0 ] || fail "swerve --help exited $rc"
    echo "$out" | grep -q '^Usage: swerve' || fail "swerve --help has no 'Usage: swerve' line"
    "$SWERVE" --no-such-flag >/dev/null 2>&1
    rc=$?
    [ $rc -eq 2 ] || fail "an unknown flag exited $rc, expected 2 (usage error)"
}

# swerve dump names the devices of frames that cansend puts on the bus: a SPARK STATUS_0 of device 2
# (REV spark-frames 2.0.0 JSON: STATUS_0 arbId 0x0205B800 + device number) and the roboRIO
# heartbeat (0x01011840).
t_dump_decodes_cansend() {
    need_cmd dump
    txt=$OUT/logs/$CURRENT.txt
    # in the background SIGINT is ignored (non-interactive shell), so stop it with SIGTERM
    timeout -s TERM 6 "$SWERVE" dump -i "$IFACE" >"$txt" 2>"$txt.err" &
    pid=$!
    sleep 2
    cansend "$IFACE" 0205B802#0000000000000000 || fail "cansend failed"
    cansend "$IFACE" 01011840#0000000000000000 || fail "cansend failed"
    wait $pid
    cat "$txt" "$txt.err"
    grep -q 'REV SPARK #2' "$txt" || fail "swerve dump printed no 'REV SPARK #2' line for 0205B802"
    grep -q 'roboRIO' "$txt" || fail "swerve dump printed no 'roboRIO' line for 01011840"
    note "$(grep -c . "$txt") lines"
}

# REV SPARK arbitration IDs: device type 2 (motor controller), manufacturer 5 (REV) in bits 24..16
# (FRC CAN ID layout, WPILib "FRC CAN Device Specifications"), so candump shows 0205xxxx.
# The simulator plays the profile's robot: periodic SPARK frames, and never the roboRIO heartbeat
# (0x01011840) unless a scenario asks for it.
t_sim_traffic() {
    need_cmd sim
    need_profile
    start_sim
    rx=$OUT/logs/$CURRENT.rx
    timeout -s INT 3 candump -L "$IFACE" >"$rx" 2>&1
    stop_sim
    total=$(grep -c " $IFACE " "$rx")
    [ "$total" -gt 0 ] || fail "no frames captured in 3 s"
    # the device number is the low 6 bits of the ID, i.e. of its last two hex digits
    devices=$(strip_time "$rx" | sed -n 's/^[^ ]* 0205[0-9A-F]\{2\}\([0-9A-F]\{2\}\)#.*/\1/p' |
        sort -u | while read -r h; do echo $((0x$h % 64)); done | sort -un | tr '\n' ' ')
    [ -n "$devices" ] || fail "no REV SPARK frames (0205xxxx) among $total frames"
    if grep -q " $IFACE 01011840#" "$rx"; then
        fail "the simulator sent a roboRIO heartbeat (01011840) without a scenario asking for it"
    fi
    note "$total frames in 3 s, REV SPARK devices: $devices"
}

t_dump_live() {
    need_cmd sim dump
    need_profile
    start_sim
    txt=$OUT/logs/$CURRENT.txt
    json=$OUT/logs/$CURRENT.json
    timeout -s TERM 3 "$SWERVE" dump -i "$IFACE" >"$txt" 2>"$txt.err"
    timeout -s TERM 3 "$SWERVE" dump -i "$IFACE" --json >"$json" 2>"$json.err"
    stop_sim
    echo "--- dump (text), first lines:"
    head -n 20 "$txt"
    cat "$txt.err"
    echo "--- dump --json, first lines:"
    head -n 5 "$json"
    cat "$json.err"
    grep -q 'REV SPARK #' "$txt" || fail "swerve dump -i $IFACE printed no 'REV SPARK #' line"
    n=$(grep -c . "$json")
    [ "$n" -gt 0 ] || fail "swerve dump --json printed nothing"
    notjson=$(grep -cv '^{.*}$' "$json")
    [ "$notjson" -eq 0 ] || fail "swerve dump --json printed $notjson lines that are not one JSON object"
    note "$(grep -c . "$txt") text lines, $n JSON lines"
}

# swerve dump reads candump's own log format: one decoded line per captured frame.
t_dump_log() {
    need_cmd sim dump
    need_profile
    start_sim
    log=$OUT/logs/$CURRENT.candump.log
    timeout -s INT 2 candump -L "$IFACE" >"$log" 2>&1
    stop_sim
    frames=$(grep -c " $IFACE " "$log")
    [ "$frames" -gt 0 ] || fail "candump captured nothing"
    "$SWERVE" dump --log "$log" --json >"$OUT/logs/$CURRENT.json" 2>"$OUT/logs/$CURRENT.err"
    rc=$?
    cat "$OUT/logs/$CURRENT.err"
    [ $rc -eq 0 ] || fail "swerve dump --log exited $rc"
    lines=$(grep -c '^{' "$OUT/logs/$CURRENT.json")
    [ "$lines" -eq "$frames" ] || fail "swerve dump --log printed $lines objects for $frames frames"
    note "$frames frames decoded"
}

# probe against the simulated robot over the real bus, in the bring-up order: its SPARKs come as
# REV ships them, so the first probe reports configuration drift (exit 1); after `swerve
# configure` every device is present and nothing is wrong (exit 0).
t_probe() {
    need_cmd sim probe configure
    need_profile
    start_sim
    json=$OUT/logs/$CURRENT.json
    "$SWERVE" probe -i "$IFACE" --profile "$PROFILE" --json >"$json.fresh" 2>"$json.fresh.err"
    rc_fresh=$?
    "$SWERVE" configure -i "$IFACE" --profile "$PROFILE" >"$json.configure" 2>&1
    rc_configure=$?
    "$SWERVE" probe -i "$IFACE" --profile "$PROFILE" --json >"$json" 2>"$json.err"
    rc=$?
    stop_sim
    echo "--- first probe (factory-fresh SPARKs): exit $rc_fresh"
    cat "$json.fresh" "$json.fresh.err"
    echo "--- configure: exit $rc_configure"
    cat "$json.configure"
    echo "--- probe after configure: exit $rc"
    cat "$json" "$json.err"
    [ $rc_fresh -eq 1 ] || fail "probe exited $rc_fresh on factory-fresh SPARKs, expected 1 (drift)"
    json_flat "$json.fresh" | grep -q '"config_drift":\[{' ||
        fail "the first probe reported no config_drift on factory-fresh SPARKs"
    [ $rc_configure -eq 0 ] || fail "swerve configure exited $rc_configure"
    [ $rc -eq 0 ] || fail "swerve probe exited $rc against the configured simulator"
    json_flat "$json" | grep -q '"config_drift":\[{' && fail "drift left after configure"
    flat=$(json_flat "$json")
    echo "$flat" | grep -q '"status":"present"' || fail "probe reported no device present"
    for bad in missing duplicate unexpected wrong_type; do
        echo "$flat" | grep -q "\"status\":\"$bad\"" && fail "probe reported a $bad device"
    done
    echo "$flat" | grep -q '"roborio":false' || fail "probe did not report roborio:false"
    note "$(echo "$flat" | grep -o '"status":"present"' | grep -c .) devices present"
}

# swerve configure over the real bus against `swerve sim -i IFACE`: on factory-fresh SPARKs
# --dry-run finds differences and writes nothing (exit 1); configure writes them, waits for
# every PARAMETER_WRITE_RESPONSE and verifies (exit 0); a second dry run finds nothing to change
# (the SPARKs kept it); --persist is confirmed by every SPARK. The time configure took for all
# 8 SPARKs (its duration_s, on the bus clock) is noted: a benchmark figure, not a limit.
t_configure() {
    need_cmd sim configure
    need_profile
    start_sim
    out=$OUT/logs/$CURRENT
    "$SWERVE" configure -i "$IFACE" --profile "$PROFILE" --dry-run --json >"$out.dry.json" 2>"$out.dry.err"
    rc_dry=$?
    "$SWERVE" configure -i "$IFACE" --profile "$PROFILE" --json >"$out.json" 2>"$out.err"
    rc=$?
    "$SWERVE" configure -i "$IFACE" --profile "$PROFILE" --dry-run --json >"$out.again.json" 2>"$out.again.err"
    rc_again=$?
    "$SWERVE" configure -i "$IFACE" --profile "$PROFILE" --persist --json >"$out.persist.json" 2>"$out.persist.err"
    rc_persist=$?
    stop_sim
    for f in dry "" again persist; do
        echo "--- configure ${f:-(write)}:"
        cat "$out${f:+.$f}.json" "$out${f:+.$f}.err"
    done
    [ $rc_dry -eq 1 ] || fail "configure --dry-run exited $rc_dry on factory-fresh SPARKs, expected 1"
    json_flat "$out.dry.json" | grep -q '"status":"differs"' || fail "the dry run found nothing to change"
    json_flat "$out.dry.json" | grep -q '"written":0,"duration_s"' || fail "the dry run wrote something"
    [ $rc -eq 0 ] || fail "swerve configure exited $rc against the simulator"
    flat=$(json_flat "$out.json")
    echo "$flat" | grep -q '"status":"failed"' && fail "a parameter failed to configure"
    echo "$flat" | grep -q '"status":"written"' || fail "configure wrote nothing to factory-fresh SPARKs"
    n=$(echo "$flat" | grep -o '"ok":true' | grep -c .)
    [ "$n" -eq 8 ] || fail "$n SPARKs hold the configuration, expected 8"
    [ $rc_again -eq 0 ] || fail "a second --dry-run exited $rc_again: the SPARKs did not keep the configuration"
    json_flat "$out.again.json" | grep -q '"status":"written"' && fail "the second dry run reports writes"
    [ $rc_persist -eq 0 ] || fail "configure --persist exited $rc_persist"
    json_flat "$out.persist.json" | grep -q '"persisted":true,"written"' || fail "not every SPARK confirmed the persist"
    written=$(echo "$flat" | sed -n 's/.*"written":\([0-9]*\),.*/\1/p')
    secs=$(echo "$flat" | sed -n 's/.*"duration_s":\([0-9.eE+-]*\).*/\1/p')
    again=$(json_flat "$out.again.json" | sed -n 's/.*"duration_s":\([0-9.eE+-]*\).*/\1/p')
    note "8 SPARKs configured ($written parameters written, verified) in ${secs} s; verify-only dry run ${again} s"
}

# probe finds, over the real bus, a missing device, two SPARKs sharing an ID (told apart by their
# 2 s unique-id broadcasts) and a roboRIO heartbeat; each time it exits 1 (problems found).
t_probe_finds_faults() {
    need_cmd sim probe
    need_profile
    found=
    for fault in missing duplicate roborio_present; do
        scenario_file "$fault"
        start_sim --scenario "$SCENARIO"
        json=$OUT/logs/$CURRENT.$fault.json
        "$SWERVE" probe -i "$IFACE" --profile "$PROFILE" --json >"$json" 2>"$json.err"
        rc=$?
        stop_sim
        echo "--- $fault: probe exited $rc"
        cat "$json" "$json.err"
        [ $rc -eq 1 ] || fail "probe exited $rc with scenario $fault, expected 1"
        flat=$(json_flat "$json")
        case $fault in
            missing) want='"status":"missing"' ;;
            duplicate) want='"status":"duplicate"' ;;
            roborio_present) want='"roborio":true' ;;
        esac
        echo "$flat" | grep -q "$want" || fail "probe's report has no $want with scenario $fault"
        found="$found $fault"
    done
    note "found:$found"
}

# offsets recovers the scenario's true magnet offsets over the real bus, within 0.5 degrees
# (the in-process tests ask 0.1 degrees; over a real bus the samples arrive on real time).
t_offsets() {
    need_cmd sim offsets
    need_profile
    # The one scenario whose true offsets differ from the profile's (the others follow it).
    scenario_file stale_offsets
    # `swerve offsets` measures with the wheels facing forward: a person lines them up first. The
    # in-process tests do that through the simulator's API; across processes `swerve sim` must
    # offer it as an option.
    "$SWERVE" sim --help 2>/dev/null | grep -q -- '--wheels-forward' ||
        skip "swerve sim has no --wheels-forward option to line the simulated wheels up before offsets"
    start_sim --scenario "$SCENARIO" --wheels-forward
    json=$OUT/logs/$CURRENT.json
    "$SWERVE" offsets -i "$IFACE" --profile "$PROFILE" --json >"$json" 2>"$json.err"
    rc=$?
    stop_sim
    cat "$json" "$json.err"
    # 1 = measured, with warnings: the scenario's true offsets are not the profile's, and
    # `offsets` says so ("... from the profile's offset"); 2 = could not measure.
    [ $rc -eq 0 ] || [ $rc -eq 1 ] || fail "swerve offsets exited $rc against the simulator"
    # measured: one "corner offset" pair per line, from each {...} object of the report
    { json_flat "$json" | tr '{' '\n'; echo; } |
        sed -n 's/.*"corner":"\([a-z_]*\)".*"offset_rotations":\([-0-9.eE+]*\).*/\1 \2/p;
                s/.*"offset_rotations":\([-0-9.eE+]*\).*"corner":"\([a-z_]*\)".*/\2 \1/p' \
        >"$OUT/logs/$CURRENT.measured"
    # truth: the scenario's [true_offset_rotations] table
    sed -n '/^\[true_offset_rotations\]/,/^\[/s/^\([a-z_]*\) *= *\([-0-9.eE+]*\).*/\1 \2/p' "$SCENARIO" \
        >"$OUT/logs/$CURRENT.truth"
    echo "--- measured:"; cat "$OUT/logs/$CURRENT.measured"
    echo "--- true ($SCENARIO):"; cat "$OUT/logs/$CURRENT.truth"
    n=$(sort -u "$OUT/logs/$CURRENT.measured" | grep -c .)
    [ "$n" -eq 4 ] || fail "offsets reported $n corners with offset_rotations, expected 4"
    bad=$(awk 'NR == FNR { truth[$1] = $2; next }
        { if (!($1 in truth)) { print $1 " is not in the scenario"; next }
          d = $2 - truth[$1]; d = d - int(d); if (d < 0) d = -d; if (d > 0.5) d = 1 - d;
          if (d * 360 > 0.5) printf "%s measured %s, true %s (%.2f deg off); ", $1, $2, truth[$1], d * 360 }' \
        "$OUT/logs/$CURRENT.truth" "$OUT/logs/$CURRENT.measured")
    [ -z "$bad" ] || fail "$bad"
    note "4 corners within 0.5 deg of the scenario's true offsets"
}

# check --arm against a healthy simulated robot over the real bus: probe, offsets, the step tests,
# drive direction, module order and gyro sign all pass (or skip, with a reason); none fails.
t_check() {
    need_cmd sim check
    need_profile
    start_sim
    json=$OUT/logs/$CURRENT.json
    junit=$OUT/logs/$CURRENT.junit.xml
    motion "$json" "$json.err" check -i "$IFACE" --profile "$PROFILE" --arm --json --junit "$junit"
    stop_sim
    cat "$json" "$json.err"
    [ $rc -eq 0 ] || fail "swerve check exited $rc against a healthy simulated robot"
    flat=$(json_flat "$json")
    echo "$flat" | grep -q '"status":"pass"' || fail "check reported no passing check"
    echo "$flat" | grep -q '"status":"fail"' && fail "check reported a failing check on a healthy robot"
    for c in probe step. drive_direction. module_order; do
        echo "$flat" | grep -q "\"name\":\"$c[a-z_]*\",\"status\":\"pass\"" ||
            fail "check has no passing '$c' check"
    done
    grep -q '<testsuites' "$junit" || fail "check --junit wrote no JUnit XML to $junit"
    grep -q 'failures="0"' "$junit" || fail "the JUnit XML counts failures on a healthy robot"
    note "$(echo "$flat" | grep -o '"status":"pass"' | grep -c .) checks passed"
}

# An inverted spin motor on the simulated robot: check must find it (exit 1), over real SocketCAN.
t_check_finds_fault() {
    need_cmd sim check
    need_profile
    need_scenario inverted_spin
    start_sim --scenario "$SCENARIO"
    json=$OUT/logs/$CURRENT.json
    MOTION_EXPECT=1
    motion "$json" "$json.err" check -i "$IFACE" --profile "$PROFILE" --arm --json
    MOTION_EXPECT=0
    stop_sim
    cat "$json" "$json.err"
    [ $rc -eq 1 ] || fail "swerve check exited $rc with an inverted spin motor, expected 1"
    json_flat "$json" | grep -q '"name":"step.front_left","status":"fail"' ||
        fail "check did not fail step.front_left (the scenario inverts front_left's spin motor)"
    note "scenario $(basename "$SCENARIO"): check exited 1, step.front_left failed"
}

# Two corners' motors swapped on the simulated robot: check's module-order test names them.
# swerve drive headless over the real bus: without --arm nothing is enabled; with --arm the
# simulated SPARKs see a fresh heartbeat, the robot drives and the odometry follows.
t_drive() {
    need_cmd sim drive
    need_profile
    start_sim
    script=$OUT/logs/$CURRENT.script
    printf '0.3 drive 0.6 0 0\n1.5 drive 0 0 0.5\n2.5 stop\n3.0 quit\n' >"$script"
    json=$OUT/logs/$CURRENT.json
    "$SWERVE" drive -i "$IFACE" --profile "$PROFILE" --script "$script" --json \
        >"$json.noarm" 2>"$json.noarm.err"
    noarm=$?
    motion "$json" "$json.err" drive -i "$IFACE" --profile "$PROFILE" --arm --script "$script" --json
    stop_sim
    cat "$json" "$json.err"
    [ $noarm -eq 0 ] || fail "swerve drive without --arm exited $noarm, expected 0"
    json_flat "$json.noarm" | grep -q '"arms":0' || fail "swerve drive armed without --arm"
    [ $rc -eq 0 ] || fail "swerve drive --arm exited $rc against a healthy simulated robot"
    flat=$(json_flat "$json")
    echo "$flat" | grep -q '"arms":1' || fail "swerve drive --arm did not arm"
    hb=$(echo "$flat" | sed -n 's/.*"heartbeats":\([0-9]*\).*/\1/p')
    armed=$(echo "$flat" | sed -n 's/.*"armed_s":\([0-9.eE+-]*\).*/\1/p')
    # Arming configures the SPARKs first (0.3-0.8 s in this VM), so the time armed is what the
    # script leaves after that: the heartbeat (every 20 ms, bringup::safety::HEARTBEAT_PERIOD)
    # must have kept at least 80 % of its 50 Hz over the armed time, and armed at least 1 s.
    awk -v hb="${hb:-0}" -v s="${armed:-0}" 'BEGIN { exit !(s >= 1 && hb >= 0.8 * 50 * s) }' ||
        fail "only ${hb:-0} heartbeats in ${armed:-0} s armed (50 Hz expected)"
    x=$(echo "$flat" | sed -n 's/.*"pose":\[\([-0-9.e]*\),.*/\1/p')
    awk -v x="$x" 'BEGIN { exit !(x > 0.2) }' || fail "odometry x = $x m after driving forward"
    grep -q "heartbeat fresh" "$OUT/logs/$CURRENT.sim.log" \
        || fail "the simulated SPARKs never saw a fresh heartbeat"
    note "armed once for $armed s, $hb heartbeats, odometry x $x m"
}

# tests/scenarios/swapped_corners.toml pins the seed profile's IDs; this profile has its own, so
# the test writes the shorthand (which crosses whatever the profile says).
t_check_finds_swapped_corners() {
    need_cmd sim check
    need_profile
    SCENARIO=$OUT/logs/$CURRENT.scenario.toml
    printf 'seed = 6\n[[fault]]\nkind = "swapped_corners"\ncorners = ["front_left", "front_right"]\n' \
        >"$SCENARIO"
    start_sim --scenario "$SCENARIO"
    json=$OUT/logs/$CURRENT.json
    MOTION_EXPECT=1
    motion "$json" "$json.err" check -i "$IFACE" --profile "$PROFILE" --arm --json
    MOTION_EXPECT=0
    stop_sim
    cat "$json" "$json.err"
    [ $rc -eq 1 ] || fail "swerve check exited $rc with swapped corners, expected 1"
    flat=$(json_flat "$json")
    echo "$flat" | grep -q '"name":"module_order","status":"fail"' ||
        fail "check's module_order did not fail with front_left and front_right swapped"
    echo "$flat" | grep -q '"name":"wiring.front_left","status":"fail","detail":"swapped_corners' ||
        fail "check's wiring.front_left did not name swapped_corners"
    echo "$flat" | grep -q 'inverted_spin' && fail "swapped corners reported as an inverted spin motor"
    note "wiring.front_left named swapped_corners; module_order failed as it should"
}

# check --fix --yes round trip over the real bus: the simulator plays the robot as built (started
# with the profile as shipped, plus an inverted front-left encoder); check on a copy of the
# profile names inverted_encoder and --fix --yes writes encoder_inverted into the copy; the next
# check with the fixed copy passes. The running simulator never reads the copy.
t_check_fix_round_trip() {
    need_cmd sim check
    need_profile
    scenario_file inverted_encoder
    fixed=$OUT/logs/$CURRENT.profile.toml
    cp "$PROFILE" "$fixed" || fail "cannot copy $PROFILE"
    start_sim --scenario "$SCENARIO"
    json=$OUT/logs/$CURRENT.json
    MOTION_EXPECT=1
    motion "$json" "$json.err" check -i "$IFACE" --profile "$fixed" --arm --json --fix --yes
    first=$rc
    MOTION_EXPECT=0
    motion "$json.2" "$json.2.err" check -i "$IFACE" --profile "$fixed" --arm --json
    stop_sim
    cat "$json" "$json.err" "$json.2" "$json.2.err"
    [ $first -eq 1 ] || fail "check --fix exited $first with an inverted encoder, expected 1"
    flat=$(json_flat "$json")
    echo "$flat" | grep -q '"detail":"inverted_encoderatfront_left' ||
        fail "check did not name inverted_encoder at front_left"
    echo "$flat" | grep -q '"written":true' || fail "check --fix --yes wrote nothing"
    [ -f "$fixed.bak" ] || fail "check --fix left no $fixed.bak"
    grep -q '^encoder_inverted = true' "$fixed" || fail "the fixed profile has no encoder_inverted = true"
    [ $rc -eq 0 ] || fail "check after --fix exited $rc, expected 0 (the fix did not fix the robot)"
    note "inverted_encoder named, fixed by --fix --yes, the next check passed"
}

# step --arm over the real bus: every corner passes on a healthy simulated robot (direction,
# ratio, response), and the step refuses to move anything without --arm (exit 2).
t_step() {
    need_cmd sim step
    need_profile
    start_sim
    json=$OUT/logs/$CURRENT.json
    "$SWERVE" step -i "$IFACE" --profile "$PROFILE" --json >"$json.noarm" 2>"$json.noarm.err"
    noarm=$?
    motion "$json" "$json.err" step -i "$IFACE" --profile "$PROFILE" --arm --json
    stop_sim
    cat "$json" "$json.err"
    [ $noarm -eq 2 ] || fail "swerve step without --arm exited $noarm, expected 2"
    [ $rc -eq 0 ] || fail "swerve step --arm exited $rc against a healthy simulated robot"
    flat=$(json_flat "$json")
    n=$(echo "$flat" | grep -o '"direction_ok":true' | grep -c .)
    [ "$n" -eq 4 ] || fail "step reported direction_ok:true for $n corners, expected 4"
    echo "$flat" | grep -q '"passed":false' && fail "step reported a failed step on a healthy robot"
    note "4 corners stepped, all passed"
}

# An inverted spin motor: step flags its direction (exit 1).
t_step_finds_fault() {
    need_cmd sim step
    need_profile
    scenario_file inverted_spin
    start_sim --scenario "$SCENARIO"
    json=$OUT/logs/$CURRENT.json
    MOTION_EXPECT=1
    motion "$json" "$json.err" step front_left -i "$IFACE" --profile "$PROFILE" --arm --json
    MOTION_EXPECT=0
    stop_sim
    cat "$json" "$json.err"
    [ $rc -eq 1 ] || fail "swerve step exited $rc with an inverted spin motor, expected 1"
    json_flat "$json" | grep -q '"direction_ok":false' ||
        fail "step did not report direction_ok:false for front_left"
    note "front_left's inverted spin motor found"
}

# The navX over its real USB serial protocol: `swerve sim -i IFACE --navx-pty PATH` plays it on a
# pseudo-terminal linked at PATH, and a profile whose `[gyro] port = PATH` reads it as it reads
# /dev/ttyACM0: `swerve gyro` (no CAN needed) sees it fresh at the asked 100 Hz, `drive --arm`
# stays field-relative on it, and `check --arm` passes its gyro checks with it.
# navx_setup: a shipped profile whose gyro is a navX (encoders on the wire), its gyro.port pointed
# at a link, and `swerve sim --navx-pty` serving it; sets PROFILE and link.
navx_setup() {
    "$SWERVE" sim --help 2>/dev/null | grep -q -- '--navx-pty' || skip "swerve sim has no --navx-pty"
    NAVX_PROFILE=
    for p in "$ROOT"/profiles/*.toml; do
        if grep -Eq '^kind *= *"navx"' "$p" && ! grep -Eqi '^[^#]*kind *= *"cancoder"' "$p"; then
            NAVX_PROFILE=$p
            break
        fi
    done
    [ -n "$NAVX_PROFILE" ] || skip "no profile under profiles/ with a navX and on-the-wire encoders"
    link=$OUT/logs/$CURRENT.navx
    PROFILE=$OUT/logs/$CURRENT.profile.toml
    awk -v link="$link" '{ print } /^kind *= *"navx"/ { print "port = \"" link "\"" }' \
        "$NAVX_PROFILE" >"$PROFILE"
    grep -q "^port = \"$link\"" "$PROFILE" || fail "could not point the profile's gyro.port at $link"
    start_sim --navx-pty "$link"
    i=0
    while [ ! -e "$link" ]; do
        i=$((i + 1))
        [ $i -le 50 ] || fail "swerve sim --navx-pty made no link at $link within 5 s"
        sleep 0.1
    done
}

# The simulator's navX on a pty, read by `swerve gyro` as a real one: the stream, the status and
# the rate the tool asked for.
t_navx_pty() {
    need_cmd sim gyro
    navx_setup
    gjson=$OUT/logs/$CURRENT.gyro.json
    "$SWERVE" gyro --profile "$PROFILE" --json --duration 2 >"$gjson" 2>"$gjson.err"
    grc=$?
    stop_sim
    echo "--- gyro (exit $grc):"; cat "$gjson" "$gjson.err"
    gflat=$(json_flat "$gjson")
    [ $grc -eq 0 ] || fail "swerve gyro exited $grc on the simulated navX"
    echo "$gflat" | grep -q '"kind":"navx"' || fail "swerve gyro did not read a navX"
    echo "$gflat" | grep -q '"status":"ok"' || fail "the simulated navX was not fresh and calibrated"
    hz=$(echo "$gflat" | sed -n 's/.*"rate_hz":\([0-9.]*\).*/\1/p')
    awk -v h="$hz" 'BEGIN { exit !(h > 80 && h < 120) }' || fail "navX update rate $hz Hz, asked for 100"
    note "navX at $hz Hz over the pty"
}

# drive field-relative and check's heading checks with the navX on a pty (issue 11), on the
# MAXSwerve profile whose SPARKs also stream their absolute encoders (status 5 and 6).
t_navx_pty_motion() {
    need_cmd sim drive check
    navx_setup
    script=$OUT/logs/$CURRENT.script
    printf '0.3 drive 0.6 0 0.3\n2.0 stop\n2.5 quit\n' >"$script"
    djson=$OUT/logs/$CURRENT.drive.json
    motion "$djson" "$djson.err" drive -i "$IFACE" --profile "$PROFILE" --arm --script "$script" --json
    drc=$rc
    cjson=$OUT/logs/$CURRENT.check.json
    # The checks that read the heading (drive direction, gyro sign; issue 11).
    cplan=$OUT/logs/$CURRENT.plan.toml
    printf 'checks = ["probe", "drive_direction", "gyro_sign"]\n' >"$cplan"
    motion "$cjson" "$cjson.err" check -i "$IFACE" --profile "$PROFILE" --arm --plan "$cplan" --json
    crc=$rc
    stop_sim
    echo "--- drive (exit $drc):"; cat "$djson" "$djson.err"
    echo "--- check (exit $crc):"; cat "$cjson" "$cjson.err"
    [ $drc -eq 0 ] || fail "swerve drive --arm exited $drc with the navX on a pty"
    dflat=$(json_flat "$djson")
    echo "$dflat" | grep -q '"field_relative":true' || fail "drive fell back to robot-relative: the navX was lost"
    echo "$dflat" | grep -q '"state":"ok"' || fail "drive's gyro did not end fresh"
    [ $crc -eq 0 ] || fail "swerve check --arm exited $crc with the navX on a pty"
    json_flat "$cjson" | grep -q '"name":"gyro_sign","status":"pass"' || fail "check's gyro_sign did not pass"
    note "drive field-relative; gyro_sign passed"
}

# The real-time figures (benches/realtime/figures.sh): the simulator's CPU idle and under a 50 Hz
# and a 250 Hz drive loop, the loop's CPU, jitter and worst period, the frames per second; then
# the same on the navX profile, without and with the navX on a pty. With SWERVE_VCAN_PROFILE, that
# profile only (and with its navX on a pty too, if it has one). VCAN_FIGURES_SECS: seconds per
# figure (default 8). Run with VCAN_ONLY=realtime_figures.
t_realtime_figures() {
    need_cmd sim drive
    need_profile
    bench=$ROOT/benches/realtime/figures.sh
    [ -f "$bench" ] || skip "no $bench"
    navx_profile=
    for p in "$ROOT"/profiles/*.toml; do
        if grep -Eq '^kind *= *"navx"' "$p" && ! grep -Eqi '^[^#]*kind *= *"cancoder"' "$p"; then
            navx_profile=$p
            break
        fi
    done
    if [ -n "${SWERVE_VCAN_PROFILE:-}" ]; then
        navx_profile=
        grep -Eq '^kind *= *"navx"' "$PROFILE" && navx_profile=$PROFILE
    fi
    : >"$OUT/logs/$CURRENT.txt"
    for run in plain navx_plain navx; do
        case $run in
            plain) [ "$PROFILE" = "$navx_profile" ] && continue; args="--profile $PROFILE" ;;
            navx_plain) [ -n "$navx_profile" ] || continue; args="--profile $navx_profile" ;;
            navx) [ -n "$navx_profile" ] || continue; args="--profile $navx_profile --navx" ;;
        esac
        # shellcheck disable=SC2086
        sh "$bench" -i "$IFACE" --swerve "$SWERVE" --secs "${VCAN_FIGURES_SECS:-8}" $args \
            >>"$OUT/logs/$CURRENT.txt" 2>&1 ||
            fail "figures.sh $args exited $?: $(tail -n 3 "$OUT/logs/$CURRENT.txt")"
    done
    cat "$OUT/logs/$CURRENT.txt"
    n=$(grep -c '^figure: ' "$OUT/logs/$CURRENT.txt")
    [ "$n" -ge 3 ] || fail "figures.sh printed $n figures"
    note "$n figures (logs/$CURRENT.log)"
}

# json_check FILE NAME: the status of doctor's check NAME in its --json report FILE.
json_check() {
    json_flat "$1" | sed -n "s/.*\"name\":\"$2\",\"status\":\"\([a-z]*\)\".*/\1/p"
}

# doctor reads the interface through netlink as the kernel has it: the vcan's kind, up, its
# txqueuelen (compared with sysfs) and no controller state (a vcan has none); listening, it hears
# the simulated robot. The first run's inputs are kept (tests/fixtures/doctor/vm-vcan0.json).
t_doctor_vcan() {
    need_cmd doctor sim
    need_profile
    export SWERVE_STATE_DIR="$OUT/logs/$CURRENT.state"
    json=$OUT/logs/$CURRENT.json
    # doctor only listens: nothing of its own may appear on the idle bus.
    candump -L -n 1 -T 4000 "$IFACE" >"$OUT/logs/$CURRENT.heard" 2>&1 &
    spy=$!
    sleep 0.5
    "$SWERVE" doctor -i "$IFACE" --profile "$PROFILE" --json --listen 0.5 \
        --save-inputs "$OUT/logs/$CURRENT.inputs.json" >"$json" 2>"$json.err"
    rc=$?
    wait "$spy"
    cat "$json" "$json.err"
    [ -s "$OUT/logs/$CURRENT.heard" ] && fail "doctor sent a frame: $(cat "$OUT/logs/$CURRENT.heard")"
    [ $rc -le 1 ] || fail "swerve doctor -i $IFACE exited $rc"
    flat=$(json_flat "$json")
    q=$(cat "/sys/class/net/$IFACE/tx_queue_len")
    for want in "\"name\":\"$IFACE\"" '"link_type":280' '"kind":"vcan"' '"up":true' \
        "\"txqueuelen\":$q," '"can":null'; do
        echo "$flat" | grep -q "$want" || fail "doctor's link has no $want (sysfs txqueuelen $q)"
    done
    [ "$(json_check "$json" interface)" = pass ] || fail "interface: $(json_check "$json" interface)"
    [ "$(json_check "$json" up)" = pass ] || fail "up: $(json_check "$json" up)"
    [ "$(json_check "$json" controller_state)" = skip ] || fail "a vcan has no controller state"
    tq=$(json_check "$json" txqueuelen)
    if [ "$q" -ge 225 ]; then want_tq=pass; else want_tq=warn; fi
    [ "$tq" = "$want_tq" ] || fail "txqueuelen $q: check $tq, expected $want_tq"
    [ "$(json_check "$json" traffic)" = warn ] || fail "an idle vcan: traffic should warn"
    # With the simulated robot playing, the listen hears its SPARKs and no roboRIO.
    start_sim
    "$SWERVE" doctor -i "$IFACE" --profile "$PROFILE" --json --listen 0.5 >"$json.sim" 2>"$json.sim.err"
    stop_sim
    cat "$json.sim" "$json.sim.err"
    [ "$(json_check "$json.sim" traffic)" = pass ] || fail "traffic with the sim: $(json_check "$json.sim" traffic)"
    [ "$(json_check "$json.sim" roborio)" = pass ] || fail "roborio with the sim: $(json_check "$json.sim" roborio)"
    json_flat "$json.sim" | grep -q '"sparks":\[[0-9]' || fail "the listen heard no SPARK"
    note "$IFACE: vcan, up, txqueuelen $q ($tq); sim heard"
}

# Not CAN, and not there: `-i lo` fails as "not a CAN interface", `-i nope0` with the command
# to find the adapter (the CAN interfaces there are).
t_doctor_not_can() {
    need_cmd doctor
    export SWERVE_STATE_DIR="$OUT/logs/$CURRENT.state"
    json=$OUT/logs/$CURRENT.lo.json
    "$SWERVE" doctor -i lo --json --listen 0.5 >"$json" 2>"$json.err"
    rc=$?
    cat "$json" "$json.err"
    [ $rc -eq 1 ] || fail "doctor -i lo exited $rc, expected 1"
    [ "$(json_check "$json" interface)" = fail ] || fail "lo's interface check did not fail"
    json_flat "$json" | grep -q 'lo:notaCANinterface' || fail "doctor -i lo does not say 'not a CAN interface'"
    json=$OUT/logs/$CURRENT.nope.json
    "$SWERVE" doctor -i nope0 --json --listen 0.5 >"$json" 2>"$json.err"
    rc=$?
    cat "$json" "$json.err"
    [ $rc -eq 1 ] || fail "doctor -i nope0 exited $rc, expected 1"
    flat=$(json_flat "$json")
    echo "$flat" | grep -q '"link":null' || fail "doctor -i nope0 found a link"
    echo "$flat" | grep -q 'nope0:nosuchinterface' || fail "doctor -i nope0 does not say 'no such interface'"
    echo "$flat" | grep -q "\"commands\":\[\"swervedoctor-i$IFACE\"\]" ||
        fail "doctor -i nope0 does not point at $IFACE"
    "$SWERVE" doctor -i nope0 --listen 0.5 >"$json.txt" 2>&1
    cat "$json.txt"
    grep -q "fix: swerve doctor -i $IFACE" "$json.txt" || fail "the text report has no fix line"
    note "lo: not CAN; nope0: pointed at $IFACE"
}

# --fix on an interface of this test's own (so the other tests' vcan0 and the capture are left
# alone): a short txqueuelen is raised, a down interface brought up, a missing vcan created; each
# time doctor first reports the problem with its command, and sysfs confirms the fix.
t_doctor_fixes() {
    need_cmd doctor
    [ "$(id -u)" = 0 ] || skip "needs root (CAP_NET_ADMIN) to change interfaces"
    export SWERVE_STATE_DIR="$OUT/logs/$CURRENT.state"
    d=vcandoc0
    n=vcandoc1
    "$IP" link del "$d" 2>/dev/null; "$IP" link del "$n" 2>/dev/null
    "$IP" link add dev "$d" type vcan && "$IP" link set "$d" up || fail "cannot create $d"
    "$IP" link set "$d" txqueuelen 10 || fail "cannot set $d's txqueuelen"
    json=$OUT/logs/$CURRENT.q.json
    "$SWERVE" doctor -i "$d" --json --listen 0.2 >"$json" 2>"$json.err"
    cat "$json" "$json.err"
    [ "$(json_check "$json" txqueuelen)" = warn ] || fail "txqueuelen 10 did not warn"
    json_flat "$json" | grep -q "\"sudoiplinkset${d}txqueuelen1000\"" || fail "no txqueuelen fix command"
    "$SWERVE" doctor -i "$d" --json --fix --listen 0.2 >"$json.fix" 2>"$json.fix.err"
    cat "$json.fix" "$json.fix.err"
    json_flat "$json.fix" | grep -q '"result":"applied"' || fail "--fix applied nothing"
    q=$(cat "/sys/class/net/$d/tx_queue_len")
    [ "$q" -eq 1000 ] || fail "after --fix $d's txqueuelen is $q, expected 1000"
    [ "$(json_check "$json.fix" txqueuelen)" = pass ] || fail "txqueuelen after --fix: $(json_check "$json.fix" txqueuelen)"

    "$IP" link set "$d" down || fail "cannot take $d down"
    json=$OUT/logs/$CURRENT.down.json
    "$SWERVE" doctor -i "$d" --json --listen 0.2 >"$json" 2>"$json.err"
    cat "$json" "$json.err"
    json_flat "$json" | grep -q '"up":false' || fail "doctor did not see $d down"
    [ "$(json_check "$json" up)" = fail ] || fail "a down interface did not fail 'up'"
    "$SWERVE" doctor -i "$d" --json --fix --listen 0.2 >"$json.fix" 2>"$json.fix.err"
    cat "$json.fix" "$json.fix.err"
    flags=$(cat "/sys/class/net/$d/flags")
    [ $((flags & 1)) -eq 1 ] || fail "after --fix $d is still down (flags $flags)"
    [ "$(json_check "$json.fix" up)" = pass ] || fail "up after --fix: $(json_check "$json.fix" up)"

    json=$OUT/logs/$CURRENT.new.json
    "$SWERVE" doctor -i "$n" --json --listen 0.2 >"$json" 2>"$json.err"
    cat "$json" "$json.err"
    json_flat "$json" | grep -q "\"sudoiplinkadddev${n}typevcan\"" || fail "no command to create $n"
    "$SWERVE" doctor -i "$n" --json --fix --listen 0.2 >"$json.fix" 2>"$json.fix.err"
    cat "$json.fix" "$json.fix.err"
    [ -e "/sys/class/net/$n" ] || fail "--fix did not create $n"
    [ "$(json_check "$json.fix" interface)" = pass ] || fail "$n after --fix: $(json_check "$json.fix" interface)"
    "$IP" link del "$d"; "$IP" link del "$n"
    note "txqueuelen 10 -> 1000, down -> up, $n created"
}

# ---------------------------------------------------------------------------------------------
# The runner

if [ -n "$RUN_ONE" ]; then
    CURRENT=$RUN_ONE
    trap cleanup EXIT
    trap 'cleanup; exit 143' TERM INT
    "t_$RUN_ONE"
    exit 0
fi

for name in $(echo "$ONLY" | tr ',' ' '); do
    case " $TESTS $OPT_IN_TESTS " in
        *" $name "*) ;;
        *) echo "guest-tests.sh: no test named '$name' (tests: $TESTS $OPT_IN_TESTS)" >&2; exit 2 ;;
    esac
done

uptime_s() { cut -d ' ' -f 1 /proc/uptime; }

: >"$OUT/results.txt"
echo "swerve vcan suite: interface $IFACE, binary $SWERVE, output $OUT"
# -d reports dropped frames (as DROPCOUNT lines, moved out of the log below); as root, -r gives the
# capture socket an 8 MiB buffer so bursts under the VM's slow emulation are not lost.
rcvbuf=
[ "$(id -u)" = 0 ] && rcvbuf="-r 8388608"
# shellcheck disable=SC2086
candump -L -d $rcvbuf "$IFACE" >"$OUT/capture.raw" 2>"$OUT/capture.err" &
CAPTURE_PID=$!
sleep 0.5

passed=0 failed=0 skipped=0
for name in $TESTS $OPT_IN_TESTS; do
    if [ -n "$ONLY" ]; then
        case ",$ONLY," in *",$name,"*) ;; *) continue ;; esac
    else
        case " $OPT_IN_TESTS " in *" $name "*) continue ;; esac
    fi
    rm -f "$OUT/logs/$name.skip" "$OUT/logs/$name.detail" "$OUT/logs/$name.timeout"
    start=$(uptime_s)
    # Each test runs in its own process group (setsid), so a test that hangs is killed together
    # with everything it started (a simulator, a candump) and the next test gets a quiet bus.
    setsid sh "$SELF" --run-one "$name" -i "$IFACE" --swerve "$SWERVE" --out "$OUT" \
        --socketcan-tests "$SOCKETCAN_TESTS" >"$OUT/logs/$name.log" 2>&1 </dev/null &
    tpid=$!
    (
        ticks=$((TEST_TIMEOUT * 5))
        while [ $ticks -gt 0 ]; do
            sleep 0.2
            kill -0 "$tpid" 2>/dev/null || exit 0
            ticks=$((ticks - 1))
        done
        : >"$OUT/logs/$name.timeout"
        kill -TERM -"$tpid" 2>/dev/null
        sleep 2
        kill -KILL -"$tpid" 2>/dev/null
    ) &
    wpid=$!
    wait "$tpid"
    rc=$?
    wait "$wpid"
    kill -KILL -"$tpid" 2>/dev/null   # anything the test left running
    [ -f "$OUT/logs/$name.timeout" ] && rc=124
    secs=$(awk -v a="$start" -v b="$(uptime_s)" 'BEGIN { printf "%.1f", b - a }')
    detail=
    [ -f "$OUT/logs/$name.detail" ] && detail=$(cat "$OUT/logs/$name.detail")
    case $rc in
        0) status=PASS; passed=$((passed + 1)) ;;
        77) status=SKIP; skipped=$((skipped + 1)); detail=$(cat "$OUT/logs/$name.skip") ;;
        124) status=FAIL; failed=$((failed + 1)); detail="timed out after $TEST_TIMEOUT s" ;;
        *) status=FAIL; failed=$((failed + 1)); [ -n "$detail" ] || detail="exited $rc" ;;
    esac
    printf '%s\t%s\t%s\t%s\n' "$name" "$status" "$secs" "$detail" >>"$OUT/results.txt"
    printf '%-4s  %-26s %6ss  %s\n' "$status" "$name" "$secs" "$detail"
    if [ "$status" = FAIL ] && [ -z "$BRIEF" ]; then
        sed 's/^/      | /' "$OUT/logs/$name.log" | tail -n 40
    fi
done

kill -TERM "$CAPTURE_PID" 2>/dev/null
wait "$CAPTURE_PID" 2>/dev/null
grep -v 'DROPCOUNT' "$OUT/capture.raw" >"$OUT/capture.log"
drops=$(grep 'DROPCOUNT' "$OUT/capture.raw" | tail -n 1 | sed -n 's/.*total drops \([0-9]*\).*/\1/p')
rm -f "$OUT/capture.raw"
echo "${drops:-0}" >"$OUT/capture.drops"
frames=$(grep -c " $IFACE " "$OUT/capture.log")
echo "capture: $frames frames on $IFACE in $OUT/capture.log (candump log format)${drops:+, $drops frames dropped by the capture}"
echo "$passed passed, $failed failed, $skipped skipped"
[ "$failed" -eq 0 ]
