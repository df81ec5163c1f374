#!/usr/bin/env bash
# Mutation testing of the Rust cores with cargo-mutants (`cargo install cargo-mutants`).
#
#   scripts/mutants.sh list   [CRATE...]          count the mutants per crate
#   scripts/mutants.sh run    CRATE [K/N] [FILE]  run shard K of N (default 1/1) of CRATE,
#                                                 optionally only the mutants of one source FILE
#   scripts/mutants.sh all    CRATE N             every shard of CRATE in turn, skipping the
#                                                 shards already done (resume after a stop)
#   scripts/mutants.sh diff   [BASE]              the mutants in the diff against BASE (default:
#                                                 the merge base with main, or on main itself
#                                                 HEAD~1, its previous, CI-passed commit); exits 0 at
#                                                 once when the diff touches no core; installs
#                                                 cargo-mutants if it is missing; stops after
#                                                 MUTANTS_DIFF_BUDGET_S (300) s; survivors fail
#                                                 only with MUTANTS_STRICT=1
#   scripts/mutants.sh score  [CRATE...]          caught / viable per crate over the shards run,
#                                                 with its 95 % interval (Wilson)
# MUTANTS_AGAIN=1 scripts/mutants.sh run CRATE K/N  retests the shard's missed mutants only,
#                                                 after new tests
#
# Mutants build in the `mutants` profile (.cargo/mutants.toml; opt-level 1, debug assertions
# on): ~4 s a mutant on a quiet 2-core machine.
# Shards are round-robin (mutant i on shard i mod N), so any one shard is a sample spread over
# every file of the crate. Each shard writes target/mutation/CRATE/K-of-N/mutants.out; a shard whose outcomes.json is
# complete is not run again. The cores' test suites run under mutation with the exhaustive
# no-panic fuzz shrunk to 64 cases (NO_PANIC_CASES; it checks that bad input gives an error,
# and at 4096 cases it alone takes most of a mutant's test time) and proptest's own cases as
# the tests set them. Every mutant gets a timeout of 3x the clean test time (cargo-mutants'
# default) and at least 60 s.
set -euo pipefail
cd "$(dirname "$0")/.."
CORES=(ilc_core oct_geom insertion)
export NO_PANIC_CASES="${NO_PANIC_CASES:-64}"
export CARGO_TERM_QUIET=true
NICE=(nice -n 10)

have() {
    if ! cargo mutants --version >/dev/null 2>&1; then
        echo "mutants.sh: cargo-mutants is not installed (cargo install --locked cargo-mutants)" >&2
        exit 3
    fi
}

common=(--no-shuffle --sharding round-robin --minimum-test-timeout 60)

case "${1:-}" in
list)
    have
    shift
    for c in "${@:-${CORES[@]}}"; do
        printf '%s %s\n' "$c" "$(cargo mutants --list -p "$c" | wc -l)"
    done
    ;;
run)
    have
    crate="${2:?crate}"
    shard="${3:-1/1}"
    file="${4:-}"
    out="target/mutation/$crate/${shard/\//-of-}${file:+-$(basename "$file" .rs)}"
    args=("${common[@]}" -p "$crate" --shard "$shard" --output "$out")
    if [ -f "$out/mutants.out/outcomes.json" ] && grep -q '"end_time"' "$out/mutants.out/outcomes.json"; then
        if [ "${MUTANTS_AGAIN:-0}" != 1 ]; then
            echo "mutants.sh: $out already done (MUTANTS_AGAIN=1 retests its missed mutants)" >&2
            exit 0
        fi
        # the same sample after new tests: only the mutants it missed are built again (each
        # named by an escaped regex), into $out/again; `score` adds the catches to the sample's
        # (cargo mutants --iterate would re-shard what is left, a different sample)
        missed="$out/mutants.out/missed.txt"
        [ -s "$missed" ] || { echo "mutants.sh: $out missed nothing" >&2; exit 0; }
        args=(--no-shuffle --minimum-test-timeout 60 -p "$crate" --output "$out/again")
        while IFS= read -r m; do
            args+=(-F "^$(printf '%s' "$m" | sed 's#[][\.*^$+?(){}|]#\\&#g')\$")
        done <"$missed"
    fi
    mkdir -p "$out"
    [ -n "$file" ] && args+=(--file "$file")
    # MUTANTS_IN_PLACE=1: mutate the worktree itself and reuse its built target (much faster on
    # a loaded machine than a copy, whose dependencies rebuild; do not edit or commit the cores
    # meanwhile). MUTANTS_TEST_ARGS: cargo test's target selection, e.g. "--lib" or "--lib --tests".
    if [ "${MUTANTS_IN_PLACE:-0}" = 1 ]; then
        # one tree, so one job; the built target stands for the baseline (its tests passed)
        args+=(--in-place --baseline skip --timeout 120)
    else
        # MUTANTS_JOBS copies of the tree build and test mutants side by side (default 1)
        args+=(--jobs "${MUTANTS_JOBS:-1}" --baseline run --copy-target true)
    fi
    # shellcheck disable=SC2206
    [ -n "${MUTANTS_TEST_ARGS:-}" ] && args+=(-- ${MUTANTS_TEST_ARGS})
    # cargo-mutants exits 2 when mutants survive and 3 when some time out (caught): results,
    # not failures of the script
    "${NICE[@]}" cargo mutants "${args[@]}" || { s=$?; [ "$s" -eq 2 ] || [ "$s" -eq 3 ]; }
    ;;
all)
    crate="${2:?crate}"
    n="${3:?shards}"
    for k in $(seq 0 $((n - 1))); do
        "$0" run "$crate" "$k/$n"
    done
    ;;
diff)
    have
    base="${2:-}"
    if [ -z "$base" ]; then
        # a branch: where it left main; main itself (CI's clone): its previous commit
        for ref in origin/main main; do
            base="$(git merge-base HEAD "$ref" 2>/dev/null || true)"
            [ -n "$base" ] && break
        done
        if [ -z "$base" ] || [ "$base" = "$(git rev-parse HEAD)" ]; then
            base="$(git rev-parse HEAD~1 2>/dev/null || true)"
        fi
    fi
    if [ -z "$base" ]; then
        echo "mutants.sh diff: no base commit to compare with: skipped" >&2
        exit 0
    fi
    git diff "$base" -- 'crates/ilc_core/src/*.rs' 'crates/ilc_core/src/**/*.rs' \
        'crates/oct_geom/src/*.rs' 'crates/insertion/src/*.rs' >target/mutants.diff
    if [ ! -s target/mutants.diff ]; then
        echo "mutants.sh diff: no core source changed since ${base:0:12}: skipped" >&2
        exit 0
    fi
    if ! cargo mutants --version >/dev/null 2>&1; then
        cargo install --locked --quiet cargo-mutants
    fi
    status=0
    mkdir -p target/mutation
    # in place, in the test profile: CI's clone is disposable and its `cargo test` step has
    # already built that profile, so no dependency is rebuilt within the budget (each mutant
    # is restored before the next)
    timeout "${MUTANTS_DIFF_BUDGET_S:-300}" "${NICE[@]}" cargo mutants --no-shuffle --in-place --baseline skip \
        --profile test --timeout 120 --in-diff target/mutants.diff --output target/mutation/diff || status=$?
    missed=target/mutation/diff/mutants.out/missed.txt
    if [ -s "$missed" ]; then
        echo "mutants.sh diff: mutants of this change that no test catches:" >&2
        cat "$missed" >&2
    fi
    case $status in
    0) ;;
    124) echo "mutants.sh diff: stopped after ${MUTANTS_DIFF_BUDGET_S:-300} s (CI's budget); the rest not run" >&2 ;;
    2) [ "${MUTANTS_STRICT:-0}" = 1 ] && exit 2 ;;
    3) ;;  # timeouts: a mutant that hangs the tests is caught
    *) exit "$status" ;;
    esac
    ;;
score)
    shift
    python3 - "${@:-${CORES[@]}}" <<'EOF'
import math, pathlib, sys

def lines(d, name):
    f = d / name
    return [l for l in f.read_text().splitlines() if l.strip()] if f.exists() else []

def wilson(k, n, z=1.96):
    # Wilson's 95 % interval for a share k/n, the sample being a round-robin draw of the crate
    p = k / n
    mid = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return 100 * (mid - half), 100 * (mid + half)

for crate in sys.argv[1:]:
    total = {"caught": 0, "timeout": 0, "missed": 0, "unviable": 0}
    for d in sorted(pathlib.Path("target/mutation", crate).glob("*/mutants.out")):
        run = {k: len(lines(d, f"{k}.txt")) for k in ("caught", "timeout", "missed", "unviable")}
        again = d.parent / "again" / "mutants.out"
        if again.exists():
            # the sample's missed mutants retested after new tests (MUTANTS_AGAIN=1); only its
            # own count (cargo-mutants adds some struct-field mutants to any -F selection)
            missed = set(lines(d, "missed.txt"))
            ac = [m for m in lines(again, "caught.txt") if m in missed]
            at = [m for m in lines(again, "timeout.txt") if m in missed]
            run["caught"] += len(ac)
            run["timeout"] += len(at)
            run["missed"] = len(missed) - len(ac) - len(at)
            run["caught_since"] = len(ac) + len(at)
        for k in total:
            total[k] += run[k]
        c = run["caught"] + run["timeout"]
        n = c + run["missed"]
        share = f"{100 * c / n:.1f} %, 95 % interval {wilson(c, n)[0]:.1f}-{wilson(c, n)[1]:.1f} %" if n else "-"
        print(f"  {d.parent.name}: {c}/{n} viable caught ({share}); {run}")
    caught = total["caught"] + total["timeout"]
    viable = caught + total["missed"]
    if viable:
        lo, hi = wilson(caught, viable)
        print(f"{crate}: {caught}/{viable} viable caught ({100 * caught / viable:.1f} %, "
              f"95 % interval {lo:.1f}-{hi:.1f} %); {total}")
    else:
        print(f"{crate}: no mutant run")
EOF
    ;;
*)
    sed -n '2,19p' "$0"
    exit 64
    ;;
esac
