#!/usr/bin/env bash
# Smoke test of the frozen programs (build them first: bash packaging/build.sh).
#
#     bash packaging/smoke_test.sh [BUNDLE_DIR]      (default dist/disasm-gui)
#
# The programs run from outside the source tree with a bare environment (no virtual
# environment, no PYTHONPATH, HOME in build/smoke/), so they can only use what the bundle
# holds. Checks:
#   1. `disasm --version` and `disasm-gui --version` print the version of disasm_gui/__init__.py,
#      and the bundle holds the package metadata that version comes from;
#   2. `disasm plan` on a bundled product (products/desktop_pc.yaml, servo costs on, so the
#      frozen Pinocchio loads the bundled UR5) writes a disasm-plan/1 plan as valid JSON;
#   3. `disasm-gui --screenshot` (offscreen, default product) writes a PNG that is not blank.
# Prints each check's duration; exits 1 at the first failure. The outputs stay in build/smoke/.
set -euo pipefail
if [ -n "${1:-}" ]; then
    bundle=$(cd "$1" 2>/dev/null && pwd) || { echo "smoke: FAIL: no folder $1" >&2; exit 1; }
fi
cd "$(dirname "$0")/.."
bundle=${bundle:-$(pwd)/dist/disasm-gui}
[ -x "$bundle/disasm" ] && [ -x "$bundle/disasm-gui" ] || {
    echo "smoke: FAIL: no disasm and disasm-gui programs in $bundle (run packaging/build.sh)" >&2
    exit 1
}
version=$(sed -n 's/^__version__ = "\(.*\)"$/\1/p' disasm_gui/__init__.py)
work=$(pwd)/build/smoke
rm -rf "$work" && mkdir -p "$work"
checker=$(pwd)/packaging/check_png.py
products="$bundle/_internal/products"
limit=600  # seconds any one frozen program may take

fail() { echo "smoke: FAIL: $*" >&2; exit 1; }

# frozen PROGRAM ARGS...: run a frozen program in build/smoke/ with a bare environment.
frozen() {
    (cd "$work" && env -i PATH=/usr/bin:/bin HOME="$work" LANG=C.UTF-8 \
        timeout "$limit" "$@")
}

t0=$EPOCHREALTIME
took() { awk -v a="$t0" -v b="$EPOCHREALTIME" 'BEGIN { printf "%.1f s", b - a }'; }

# 1. versions -------------------------------------------------------------------------------
t0=$EPOCHREALTIME
out=$(frozen "$bundle/disasm" --version) || fail "disasm --version exited $?"
[ "$out" = "disasm $version" ] || fail "disasm --version printed '$out', expected 'disasm $version'"
out=$(frozen "$bundle/disasm-gui" --version) || fail "disasm-gui --version exited $?"
[ "$out" = "disasm-gui $version" ] || fail "disasm-gui --version printed '$out', expected 'disasm-gui $version'"
# ... read from the package metadata in the bundle, not from a fallback in the code.
grep -qx "Version: $version" "$bundle"/_internal/disasm_gui-*.dist-info/METADATA 2>/dev/null \
    || fail "the bundle holds no disasm_gui-*.dist-info/METADATA with 'Version: $version'"
echo "smoke: ok   --version of both programs: $version, from the bundled metadata ($(took))"

# 2. disasm plan ----------------------------------------------------------------------------
t0=$EPOCHREALTIME
status=0
frozen "$bundle/disasm" plan "$products/desktop_pc.yaml" --target ram1 --json - \
    >"$work/plan.json" 2>"$work/plan.err" || status=$?
[ "$status" -eq 0 ] || fail "disasm plan exited $status: $(head -c 2000 "$work/plan.err")"
python3 - "$work/plan.json" <<'EOF' || fail "disasm plan did not write a valid plan (build/smoke/plan.json)"
import json, sys
with open(sys.argv[1], encoding="utf-8") as fh:
    plan = json.load(fh)
problems = []
if plan.get("format") != "disasm-plan/1":
    problems.append(f"format is {plan.get('format')!r}")
if plan.get("target") != "ram1":
    problems.append(f"target is {plan.get('target')!r}")
if not plan.get("steps") or (plan.get("removal_order") or [None])[-1] != "ram1":
    problems.append("the steps do not end with the target extracted")
for p in problems:
    print(f"plan.json: {p}", file=sys.stderr)
sys.exit(1 if problems else 0)
EOF
echo "smoke: ok   disasm plan desktop_pc.yaml --target ram1: valid JSON, $(wc -c <"$work/plan.json") bytes ($(took))"

# 3. disasm-gui --screenshot ------------------------------------------------------------------
t0=$EPOCHREALTIME
status=0
frozen env QT_QPA_PLATFORM=offscreen "$bundle/disasm-gui" --screenshot "$work/shot.png" \
    >"$work/gui.out" 2>"$work/gui.err" || status=$?
[ "$status" -eq 0 ] || fail "disasm-gui --screenshot exited $status: $(head -c 2000 "$work/gui.err")"
summary=$(python3 "$checker" "$work/shot.png" 2>&1) || fail "$summary"
echo "smoke: ok   disasm-gui --screenshot offscreen: ${summary#"$work/"} ($(took))"

echo "smoke: the frozen programs pass (outputs in build/smoke/)"
