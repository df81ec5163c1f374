#!/usr/bin/env bash
# Mutation testing of the Python decision modules with mutmut 2 (`pip install "mutmut==2.5.1"`,
# in the test extra).
#
#   scripts/mutmut.sh list               the modules, their files, functions and tests
#   scripts/mutmut.sh run MODULE...      mutate MODULE's decision code, one mutant at a time,
#                                        running only the tests that exercise it; resumable
#                                        (mutants already tested against the same tests are not
#                                        run again; a killed one stays killed)
#   scripts/mutmut.sh score [MODULE...]  mutants | killed | survived | timeout | score per module
#   scripts/mutmut.sh survivors MODULE   the diff of every surviving mutant
#
# mutmut 2 mutates the source file in place (and restores it after each mutant), so the
# compiled extension beside the package is the one every mutant imports; do not edit or commit
# the module while a run is in progress. Each module's cache (its results) is
# target/mutmut/MODULE/.mutmut-cache. A mutant runs `pytest -x -q -p no:cacheprovider` on the
# module's tests with hypothesis' seed pinned and a fresh hypothesis database; it times out at
# 10x the clean run (mutmut's rule) and a timeout counts as killed, listed apart; any failing
# exit of pytest is a kill. f-string mutants (text of messages and decision details) are not
# generated. MUTMUT_AGAIN=1 tests a module's survivors again; MUTMUT_COPY=1 mutates a copy of
# the package (target/mutmut/MODULE/tree) so that two modules can run side by side.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT="$PWD"
K=python/ilcrot/kinematic
D=python/ilcrot/dynamic
MODULES=(envelope gating safety stopping scan_efficient dyn_saturation dyn_gain)

# module -> files (comma-separated), functions (comma-separated qualified names; empty: all), tests
spec() {
    case "$1" in
    envelope) files=$K/envelope.py; funcs=""
        tests="tests/test_envelope_steps.py tests/test_safety.py tests/test_kinematic.py tests/test_faults.py" ;;
    gating) files=$K/gating.py; funcs=""
        tests="tests/test_gating_rules.py tests/test_safety.py tests/test_faults.py tests/test_kinematic.py" ;;
    safety) files=$K/safety.py
        funcs="SafetyEnvelope.__post_init__,SafetyEnvelope.for_robot,SafetyEnvelope.check_table,SafetyEnvelope.inside,limit_step,row_fit"
        tests="tests/test_safety_envelope_bounds.py tests/test_safety.py tests/test_kinematic.py" ;;
    stopping) files=$K/algorithm.py,$K/workspace.py
        funcs="KinematicAlgorithm.gain,KinematicAlgorithm.at_floor,KinematicAlgorithm.stop,KinematicWorkspace.finished"
        tests="tests/test_stopping_rules.py tests/test_kinematic.py tests/test_safety.py tests/test_kinematic_state.py" ;;
    scan_efficient) files=$K/scan_rounds.py; funcs="Rounds._next,Rounds.finished,Rounds.step"
        tests="tests/test_scan_efficient_stop.py tests/test_scan_efficient.py" ;;
    dyn_saturation) files=$D/learning.py,$D/saturation.py; funcs=""
        tests="tests/test_dynamic_saturation_rules.py tests/test_dynamic_saturation.py tests/test_dynamic.py" ;;
    dyn_gain) files=$D/workspace.py
        funcs="DynamicWorkspace._gains,DynamicWorkspace._nonrepeatable,DynamicWorkspace._output_segments,DynamicWorkspace.step"
        tests="tests/test_dynamic_gain_rules.py tests/test_dynamic.py tests/test_dynamic_saturation.py" ;;
    *) echo "mutmut.sh: unknown module '$1'; expected one of ${MODULES[*]}" >&2; exit 64 ;;
    esac
}

have() {
    if ! python3 -c 'import mutmut, sys; sys.exit(not mutmut.__version__.startswith("2."))' 2>/dev/null; then
        echo "mutmut.sh: mutmut 2 is not installed (pip install \"mutmut==2.5.1\", or pip install -e \".[test]\")" >&2
        exit 3
    fi
}

# A run stopped hard leaves the mutant in the file and the original beside it as FILE.bak.
restore() {
    local f g
    for f in ${files//,/ }; do
        for g in "$ROOT/$f" "${src:-$ROOT}/$f"; do
            if [ -f "$g.bak" ]; then
                mv "$g.bak" "$g"
                echo "mutmut.sh: restored $g from $g.bak" >&2
            fi
        done
    done
}

case "${1:-}" in
list)
    for m in "${MODULES[@]}"; do
        spec "$m"
        printf '%s\n  files: %s\n  functions: %s\n  tests: %s\n' "$m" "$files" "${funcs:-all}" "$tests"
    done
    ;;
run)
    have
    shift
    [ $# -gt 0 ] || { echo "mutmut.sh run: name a module (${MODULES[*]})" >&2; exit 64; }
    for m in "$@"; do
        spec "$m"
        restore
        trap restore EXIT INT TERM
        dir="$ROOT/target/mutmut/$m"
        mkdir -p "$dir"
        cp scripts/mutmut_config.py "$dir/mutmut_config.py"
        # MUTMUT_COPY=1: mutate a copy of the package (HEAD's python/ and the built core) in
        # target/mutmut/MODULE/tree, imported first, so that two modules can run side by side
        # without one's mutants reaching the other's tests
        src="$ROOT" path=""
        if [ "${MUTMUT_COPY:-0}" = 1 ]; then
            src="$dir/tree"
            if [ ! -d "$src/python" ]; then
                mkdir -p "$src"
                git archive HEAD python | tar -x -C "$src"
                cp python/ilcrot/_core*.so "$src/python/ilcrot/"
            fi
            path="$src/python"
        fi
        abs=""
        for f in ${files//,/ }; do abs="${abs:+$abs,}$src/$f"; done
        # no bytecode: a mutant of the same size written within the same second as another
        # would otherwise be run from the other's cached .pyc
        # (mutmut splits the runner into argv and runs it without a shell: a script it is)
        cat >"$dir/runner.sh" <<RUNNER
cd '$ROOT'
rm -rf '$dir/hypothesis'
export PYTHONDONTWRITEBYTECODE=1 HYPOTHESIS_STORAGE_DIRECTORY='$dir/hypothesis' PYTHONPATH='$path'
python3 -m pytest -x -q -p no:cacheprovider --hypothesis-seed=0 $tests
# mutmut 2 counts only exit status 1 as a kill; a mutant that breaks the tests' collection
# (status 2: e.g. a default built at import now raising) or pytest itself is caught too
[ \$? -eq 0 ] || exit 1
RUNNER
        if [ "${MUTMUT_AGAIN:-0}" = 1 ] && [ -f "$dir/.mutmut-cache" ]; then
            # test the survivors again (after a change the tests' hash does not see: the runner)
            python3 -c 'import sqlite3, sys; db = sqlite3.connect(sys.argv[1]); db.execute("update Mutant set status = '"'untested'"' where status = '"'bad_survived'"'"); db.commit()' "$dir/.mutmut-cache"
        fi
        runner="bash $dir/runner.sh"
        echo "== mutmut $m: $files (${funcs:-every function}); tests: $tests" >&2
        status=0
        (cd "$dir" && MUTMUT_FUNCTIONS="$funcs" nice -n 10 python3 -m mutmut run --paths-to-mutate "$abs" \
            --tests-dir "$ROOT/tests" --runner "$runner" --disable-mutation-types fstring --no-progress) || status=$?
        restore
        trap - EXIT INT TERM
        # mutmut's exit code is a bit field of the outcomes (2 survived, 4 timeout, 8 suspicious):
        # a result, not a failure of the script; 1 is a fatal error
        if [ $((status & 1)) -ne 0 ]; then
            echo "mutmut.sh: mutmut failed on $m (status $status)" >&2
            exit "$status"
        fi
    done
    ;;
score)
    shift
    python3 - "$ROOT/target/mutmut" "${@:-${MODULES[@]}}" <<'PY'
import pathlib, sqlite3, sys
base = pathlib.Path(sys.argv[1])
print("| module | mutants | killed | survived | timeout | score |")
print("|---|---|---|---|---|---|")
for m in sys.argv[2:]:
    db = base / m / ".mutmut-cache"
    if not db.exists():
        print(f"| {m} | not run | | | | |")
        continue
    rows = sqlite3.connect(db).execute("select status, count(*) from Mutant group by status").fetchall()
    n = dict(rows)
    killed, survived = n.get("ok_killed", 0) + n.get("ok_suspicious", 0), n.get("bad_survived", 0)
    timeout, untested = n.get("bad_timeout", 0), n.get("untested", 0)
    run = killed + survived + timeout
    score = f"{100 * (killed + timeout) / run:.1f} %" if run else "-"
    extra = f" ({untested} not yet run)" if untested else ""
    print(f"| {m} | {run}{extra} | {killed} | {survived} | {timeout} | {score} |")
PY
    ;;
survivors)
    have
    m="${2:?module}"
    spec "$m"
    # read-only (`mutmut show` would re-read a file that may hold a mutant into the cache): each
    # survivor is regenerated from the original source (FILE.bak while a run is in progress)
    python3 - "$ROOT/target/mutmut/$m/.mutmut-cache" <<'PY'
import difflib, os, sqlite3, sys
from mutmut import Context, RelativeMutationID, mutate
db = sqlite3.connect(sys.argv[1])
rows = db.execute("select m.id, s.filename, l.line, l.line_number, m.\"index\" from Mutant m join Line l on m.line = l.id "
                  "join SourceFile s on l.sourcefile = s.id where m.status = 'bad_survived' order by m.id").fetchall()
for mid, filename, line, number, index in rows:
    path = filename + ".bak" if os.path.exists(filename + ".bak") else filename
    with open(path, encoding="utf-8") as f:
        source = f.read()
    ctx = Context(source=source, mutation_id=RelativeMutationID(line, index, number), filename=filename, dict_synonyms=[])
    mutated, _ = mutate(ctx)
    print(f"--- mutant {mid}: {os.path.relpath(filename)}:{number + 1}")
    diff = difflib.unified_diff(source.splitlines(), mutated.splitlines(), lineterm="", n=0)
    print("\n".join(d for d in diff if d[:1] in "+-" and d[:3] not in ("---", "+++")))
PY
    ;;
*)
    sed -n '2,21p' "$0"
    exit 64
    ;;
esac
