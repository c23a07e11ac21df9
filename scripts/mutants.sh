#!/usr/bin/env bash
# Mutation testing (cargo-mutants) of the safety- and math-critical files a change touched,
# each against the test targets that exercise it. For use before a submission; not in CI.
#
#   scripts/mutants.sh            # files changed against main (committed, staged or not)
#   scripts/mutants.sh BASE       # ... against another base (a branch, a commit)
#   scripts/mutants.sh --all      # every measured file (the README's scores)
#   scripts/mutants.sh FILE...    # these measured files
#   scripts/mutants.sh --list     # only count the mutants (and check the scratch crates)
#
# MUTANTS_ITERATE=1 skips the mutants an earlier run caught or found unviable (cargo-mutants
# --iterate): after adding tests, it re-runs only the survivors. MUTANTS_TMP (default
# /tmp/swerve-mutants) holds the scratch crates; two runs at once need two.
#
# Needs `cargo install cargo-mutants`. Runs one mutant at a time (the machine is shared) at low
# priority. Results land in mutants.out/<group>/ (caught, missed, timeout, unviable); a missed
# mutant is a change to the code that no test noticed: kill it with a test, or say in the README
# why it is equivalent.
#
# Two groups are measured in a *scratch crate* instead of the whole package, because each mutant
# rebuilds the library: the whole one is ~60k lines (35-50 s a mutant here), the scratch one only
# the modules the group needs (1-3 s). The scratch crate, in $MUTANTS_TMP, has the package's name,
# edition and locked dependency versions, a lib of only those modules (copied unchanged; a parent
# `mod.rs` is generated for a nested one), and only the test targets that use nothing else of the
# library. It is honest because the layering (tests/layering.rs) keeps those modules free of the
# rest: if they were not, the scratch crate would not compile and the script stops. Two checks
# before any mutant runs: cargo-mutants lists exactly the same mutants in the scratch crate as in
# the package, and its baseline test run is green. Tests elsewhere in the package that also
# exercise these modules are left out, so a scratch score can only be lower (conservative).
set -euo pipefail
cd "$(dirname "$0")/.."
repo=$(pwd)

command -v cargo-mutants >/dev/null || {
    echo "cargo-mutants is not installed: cargo install cargo-mutants" >&2
    exit 2
}

# File group -> the test targets that exercise it (cargo arguments for the build and the test
# run: each mutant rebuilds the library and links only these).
declare -A TESTS=(
    [swerve]="--lib --test=swerve_props --test=swerve_wpilib_vectors --test=seed_equivalence --test=seed_figures"
    [safety]="--lib --test=drive_sim --test=bringup_talon"
    [rev]="--lib --test=devices_rev_conformance --test=devices_roundtrip"
    [edit]="--lib --test=profile_edit --test=profile_edit_relative"
)
# Groups measured in a scratch crate: the library modules it holds (a top-level module, or one
# nested a level down), and the data files its tests read.
declare -A SCRATCH_MODULES=(
    [swerve]="src/swerve"
    [edit]="src/input src/profile src/devices/ctre_phoenix"
)
declare -A SCRATCH_DATA=(
    [swerve]=""
    [edit]="profiles tests/fixtures/profiles"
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

list_only=0
case "${1:-}" in
    --all | --list)
        [ "$1" = --list ] && list_only=1
        # Riskiest first, so a run cut short has measured what matters most.
        first="kinematics odometry state spin input sysid"
        files=$(
            for m in $first; do echo "src/swerve/$m.rs"; done
            echo src/profile/edit.rs
            for f in src/swerve/*.rs; do
                case " $first " in *" $(basename "$f" .rs) "*) ;; *) echo "$f" ;; esac
            done
            echo src/bringup/safety.rs src/devices/rev/mod.rs
        )
        ;;
    *.rs)
        files="$*"
        ;;
    *)
        base=${1:-main}
        files=$( (git diff --name-only "$base"...HEAD; git diff --name-only HEAD) | sort -u)
        ;;
esac

declare -A PICKED=()
picked=()
for f in $files; do
    g=$(group_of "$f")
    [ -n "$g" ] && [ -f "$f" ] || continue
    PICKED[$g]+="$f "
    picked+=("$f")
done
if [ ${#picked[@]} -eq 0 ]; then
    echo "no measured file changed (src/swerve/, src/bringup/safety.rs, src/devices/rev/mod.rs, src/profile/edit.rs)"
    exit 0
fi

# Tests read the vendor reference data from ../shared beside the tree; cargo-mutants copies the
# tree into a temporary directory, so give that directory a ../shared too.
work=${MUTANTS_TMP:-/tmp/swerve-mutants}
mkdir -p "$work"
shared=$(cd .. && pwd)/shared
[ -e "$work/shared" ] || ln -s "$shared" "$work/shared"

# Dependency lines of Cargo.toml's SECTION whose crate the files under the given paths name
# (`crate_name::`): the scratch crate gets only those, at the versions Cargo.lock pins.
deps_used() {
    local section=$1 line name
    shift
    awk -v s="[$section]" '/^\[/ { on = ($0 == s); next } on && /^[a-z]/' Cargo.toml |
        while IFS= read -r line; do
            name=${line%% *}
            if grep -rqE "\\b${name//-/_}::" "$@"; then echo "$line"; fi
        done
}

# (Re)creates the scratch crate of group $1 in $work/crate-$1 (its target/ kept, so builds stay
# incremental) and prints its path.
build_scratch() {
    local g=$1 d=$work/crate-$1 m rel parent t used
    local -a top=() whole=() paths=()
    rm -rf "$d/src" "$d/tests" "$d/profiles"
    mkdir -p "$d/src" "$d/tests"
    for m in ${SCRATCH_MODULES[$g]}; do
        rel=${m#src/}
        parent=$(dirname "$rel")
        mkdir -p "$d/src/$parent"
        cp -r "$m" "$d/$m"
        paths+=("$d/$m")
        if [ "$parent" = . ]; then
            top+=("$rel")
            whole+=("$rel")
        else
            case "$parent" in */*) echo "scratch module nested too deep: $m" >&2; exit 2 ;; esac
            echo "pub mod $(basename "$rel");" >>"$d/src/$parent/mod.rs"
            top+=("$parent")
        fi
    done
    printf '//! Scratch crate of scripts/mutants.sh: only %s of swerve-bringup.\n' "${SCRATCH_MODULES[$g]}" >"$d/src/lib.rs"
    printf 'pub mod %s;\n' $(printf '%s\n' "${top[@]}" | sort -u) >>"$d/src/lib.rs"
    for t in ${TESTS[$g]}; do
        case "$t" in --test=*) ;; *) continue ;; esac
        t=${t#--test=}
        # A test target that reaches outside the copied modules does not belong here.
        used=$(grep -oE 'swerve_bringup::[a-z_]+' "tests/$t.rs" | sort -u | sed 's/swerve_bringup:://')
        for m in $used; do
            case " ${whole[*]} " in *" $m "*) ;; *)
                echo "tests/$t.rs uses swerve_bringup::$m, which the $g scratch crate lacks" >&2
                exit 2 ;;
            esac
        done
        cp "tests/$t.rs" "$d/tests/"
        [ ! -f "tests/$t.proptest-regressions" ] || cp "tests/$t.proptest-regressions" "$d/tests/"
        paths+=("$d/tests/$t.rs")
    done
    for m in ${SCRATCH_DATA[$g]}; do
        mkdir -p "$d/$(dirname "$m")"
        cp -r "$m" "$d/$m"
    done
    {
        echo '# Generated by scripts/mutants.sh from the package'"'"'s Cargo.toml; do not edit.'
        echo '[package]'
        grep -E '^(name|version|edition) = ' Cargo.toml | head -n 3
        echo 'publish = false'
        echo
        echo '[lib]'
        echo 'name = "swerve_bringup"'
        echo 'path = "src/lib.rs"'
        echo
        echo '[dependencies]'
        deps_used dependencies "${paths[@]}"
        echo
        echo '[dev-dependencies]'
        deps_used dev-dependencies "${paths[@]}"
        echo
        echo '[workspace]'
    } >"$d/Cargo.toml"
    cp Cargo.lock "$d/Cargo.lock"
    echo "$d"
}

# Debug info off: mutants are built to be tested, never debugged (less to write and link).
export CARGO_PROFILE_DEV_DEBUG=false CARGO_PROFILE_TEST_DEBUG=false

mkdir -p mutants.out
iterate=()
[ "${MUTANTS_ITERATE:-0}" = 0 ] || iterate=(--iterate)
status=0
declare -A DONE=() SCRATCH=()
for f in "${picked[@]}"; do
    g=$(group_of "$f")
    targets=()
    for t in ${TESTS[$g]}; do targets+=("--cargo-arg=$t"); done
    if [ -z "${SCRATCH_MODULES[$g]:-}" ]; then
        # The whole package, copied by cargo-mutants; one run for the group's files.
        [ -z "${DONE[$g]:-}" ] || continue
        DONE[$g]=1
        args=()
        for x in ${PICKED[$g]}; do args+=(--file "$x"); done
        [ "$g" != rev ] || args=(--file src/devices/rev/mod.rs --re "$(rev_filter)")
        echo "== ${PICKED[$g]}(whole package): $(cargo mutants --list "${args[@]}" | wc -l) mutants"
        [ $list_only = 0 ] || continue
        TMPDIR=$work nice -n 19 cargo mutants -j 1 "${iterate[@]}" --output "mutants.out/$g" "${args[@]}" "${targets[@]}" || status=$?
        continue
    fi
    [ -n "${SCRATCH[$g]:-}" ] || SCRATCH[$g]=$(build_scratch "$g")
    d=${SCRATCH[$g]}
    full=$(cargo mutants --list --file "$f")
    scratch=$(cd "$d" && cargo mutants --list --file "$f")
    if [ "$full" != "$scratch" ]; then
        echo "$f: the scratch crate ($d) lists other mutants than the package:" >&2
        diff <(echo "$full") <(echo "$scratch") >&2 || true
        exit 2
    fi
    n=$(printf '%s' "$full" | grep -c . || true)
    echo "== $f (scratch crate $d): $n mutants, the same as in the package"
    [ $list_only = 0 ] && [ "$n" -gt 0 ] || continue
    # In place: the scratch crate is already a copy, and its target/ stays warm. cargo-mutants
    # first builds and tests it unmutated (the baseline) and stops if that fails.
    (cd "$d" && nice -n 19 cargo mutants --in-place --no-shuffle "${iterate[@]}" --output "$repo/mutants.out/$(basename "$f" .rs)" \
        --file "$f" "${targets[@]}") || status=$?
done
echo "results: mutants.out/*/mutants.out/{caught,missed,timeout,unviable}.txt"
exit $status
