#!/usr/bin/env bash
# Mutation testing (cargo-mutants) of the safety- and math-critical files a change touched,
# each against the test targets that exercise it. For use before a submission; not in CI (it
# rebuilds the library once per mutant: minutes to hours).
#
#   scripts/mutants.sh            # files changed against main (committed, staged or not)
#   scripts/mutants.sh BASE       # ... against another base (a branch, a commit)
#   scripts/mutants.sh --all      # every measured file (the README's scores)
#
# Needs `cargo install cargo-mutants`. Runs one mutant at a time (`-j 1`: the machine is
# shared) at low priority. Results land in mutants.out/ (caught, missed, timeout, unviable);
# a missed mutant is a change to the code that no test noticed: kill it with a test, or say in
# the README why it is equivalent.
set -euo pipefail
cd "$(dirname "$0")/.."

command -v cargo-mutants >/dev/null || {
    echo "cargo-mutants is not installed: cargo install cargo-mutants" >&2
    exit 2
}

# File group -> the test targets that exercise it (cargo arguments for the build and the test
# run: each mutant rebuilds the library and links only these).
declare -A TESTS=(
    [swerve]="--lib --test=swerve_props --test=swerve_wpilib_vectors --test=seed_equivalence"
    [safety]="--lib --test=drive_sim"
    [rev]="--lib --test=devices_rev_conformance --test=devices_roundtrip"
    [edit]="--lib --test=profile_edit"
)
group_of() {
    case "$1" in
        src/swerve/*.rs) echo swerve ;;
        src/bringup/safety.rs) echo safety ;;
        src/devices/rev/mod.rs | src/devices/rev/tests.rs) echo rev ;;
        src/profile/edit.rs) echo edit ;;
        *) ;;
    esac
}
# In src/devices/rev/ only the setpoint and heartbeat encoders are measured: their functions,
# and the Setpoint and SecondaryHeartbeat arms of SparkMessage::encode (found by line).
rev_filter() {
    local f=src/devices/rev/mod.rs a b h lines
    a=$(grep -n 'M::Setpoint(s) => {' "$f" | tail -n 1 | cut -d: -f1)
    b=$(grep -n 'M::SetStatusesEnabled { mask, enabled } => {' "$f" | tail -n 1 | cut -d: -f1)
    h=$(grep -n 'M::SecondaryHeartbeat { enabled_sparks } => g\[0\]' "$f" | cut -d: -f1)
    lines=$( (seq "$a" $((b - 1)); echo "$h") | paste -sd '|')
    echo "(SetpointKind::|SparkMessage::setpoint|secondary_heartbeat_for|mod\.rs:($lines):)"
}

if [ "${1:-}" = "--all" ]; then
    files=$(
        ls src/swerve/*.rs
        echo src/bringup/safety.rs src/devices/rev/mod.rs src/profile/edit.rs
    )
else
    base=${1:-main}
    files=$( (git diff --name-only "$base"...HEAD; git diff --name-only HEAD) | sort -u)
fi

declare -A PICKED=()
for f in $files; do
    g=$(group_of "$f")
    [ -n "$g" ] && [ -f "$f" ] && PICKED[$g]+="$f "
done
if [ ${#PICKED[@]} -eq 0 ]; then
    echo "no measured file changed (src/swerve/, src/bringup/safety.rs, src/devices/rev/mod.rs, src/profile/edit.rs)"
    exit 0
fi

# Tests read the vendor reference data from ../shared beside the tree; cargo-mutants copies the
# tree into a temporary directory, so give that directory a ../shared too.
work=${MUTANTS_TMP:-/tmp/swerve-mutants}
mkdir -p "$work"
shared=$(cd .. && pwd)/shared
[ -e "$work/shared" ] || ln -s "$shared" "$work/shared"

status=0
for g in "${!PICKED[@]}"; do
    args=()
    for f in ${PICKED[$g]}; do args+=(--file "$f"); done
    if [ "$g" = rev ]; then
        args=(--file src/devices/rev/mod.rs --re "$(rev_filter)")
    fi
    for t in ${TESTS[$g]}; do args+=("--cargo-arg=$t"); done
    echo "== $g: ${PICKED[$g]}"
    TMPDIR=$work nice cargo mutants -j 1 --output "mutants.out/$g" "${args[@]}" || status=$?
done
echo "results: mutants.out/*/mutants.out/{caught,missed,timeout,unviable}.txt"
exit $status
