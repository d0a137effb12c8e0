#!/usr/bin/env bash
# Build the desktop bundle dist/disasm-gui/ (the programs disasm-gui and disasm, one folder).
#
#     bash packaging/build.sh
#
# Works from a clean clone: it uses the project's .venv if there is one (CI makes it), or
# else creates build/venv, installs the project with its "bundle" extra (the pinned
# PyInstaller) into it and runs packaging/disasm.spec. Set DISASM_BUILD_VENV=DIR to build in
# another virtual environment. Prints how long each part took and the bundle's size.
set -euo pipefail
cd "$(dirname "$0")/.."
export PIP_DISABLE_PIP_VERSION_CHECK=1

start=$(date +%s)

if [ -n "${DISASM_BUILD_VENV:-}" ]; then
    venv=$DISASM_BUILD_VENV
elif [ -x .venv/bin/python ]; then
    venv=.venv
else
    venv=build/venv
fi
if [ ! -x "$venv/bin/python" ]; then
    echo "build: creating $venv"
    python3 -m venv "$venv"
    "$venv/bin/python" -m pip install -q --upgrade pip
fi
"$venv/bin/python" - <<'EOF'
import sys
if sys.version_info < (3, 10):
    sys.exit(f"build: Python 3.10 or newer is needed, this is {sys.version.split()[0]}")
EOF
echo "build: installing the project and PyInstaller into $venv"
"$venv/bin/python" -m pip install -q -e ".[bundle]"
installed=$(date +%s)
echo "build: install took $(( installed - start )) s"

rm -rf dist/disasm-gui
"$venv/bin/python" -m PyInstaller --noconfirm --log-level WARN \
    --distpath dist --workpath build/pyinstaller packaging/disasm.spec

# Pinocchio, eigenpy and coal ship with their symbol tables (about 35 MB); strip those
# libraries only (the Qt, numpy and OpenCV wheels come stripped, and their patched libraries
# are best left alone).
if command -v strip >/dev/null 2>&1; then
    find dist/disasm-gui/_internal/cmeel.prefix dist/disasm-gui/_internal/pinocchio \
         dist/disasm-gui/_internal/eigenpy dist/disasm-gui/_internal/coal \
         -name '*.so*' -type f -exec strip --strip-unneeded {} +
fi
built=$(date +%s)

echo "build: PyInstaller took $(( built - installed )) s"
echo "build: dist/disasm-gui is $(du -sh dist/disasm-gui | cut -f1)" \
     "($(find dist/disasm-gui -type f | wc -l) files); total $(( built - start )) s"
