#!/usr/bin/env bash
# Build the desktop bundle dist/disasm-gui/ (the programs disasm-gui and disasm, one folder).
#
#     bash packaging/build.sh
#
# Works from a clean clone: it uses the project's .venv if there is one (CI makes it), or
# else creates build/venv, installs the project with its "bundle" extra (the pinned
# PyInstaller) into it and runs packaging/disasm.spec. Set DISASM_BUILD_VENV=DIR to build in
# another virtual environment. Prints how long each part took and the bundle's size.
# The bundle also holds install-launcher.sh and share/ (the .desktop file, AppStream
# metadata and icons), so that it can be copied elsewhere and installed from there.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
export PIP_DISABLE_PIP_VERSION_CHECK=1

start=$(date +%s)

version=$(sed -n 's/^__version__ = "\(.*\)"$/\1/p' disasm_gui/__init__.py)
if ! grep -q "<release version=\"$version\"" packaging/io.github.disasm_gui.metainfo.xml; then
    echo "build: packaging/io.github.disasm_gui.metainfo.xml has no <release version=\"$version\">" \
         "(the version in disasm_gui/__init__.py); add the release there" >&2
    exit 1
fi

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
python="$(cd "$venv" && pwd)/bin/python"
"$python" - <<'EOF'
import sys
if sys.version_info < (3, 10):
    sys.exit(f"build: Python 3.10 or newer is needed, this is {sys.version.split()[0]}")
EOF
echo "build: installing the project and PyInstaller into $venv"
"$python" -m pip install -q -e ".[bundle]"
installed=$(date +%s)
echo "build: install took $(( installed - start )) s"

# PyInstaller runs from build/, not from the source tree: there, the setuptools egg-info
# folder of the editable install would shadow the installed metadata that --version reads.
rm -rf dist/disasm-gui
mkdir -p build
(cd build && "$python" -m PyInstaller --noconfirm --log-level WARN \
    --distpath "$root/dist" --workpath "$root/build/pyinstaller" "$root/packaging/disasm.spec")

# Pinocchio, eigenpy and coal ship with their symbol tables (about 35 MB); strip those
# libraries only (the Qt, numpy and OpenCV wheels come stripped, and their patched libraries
# are best left alone).
if command -v strip >/dev/null 2>&1; then
    find dist/disasm-gui/_internal/cmeel.prefix dist/disasm-gui/_internal/pinocchio \
         dist/disasm-gui/_internal/eigenpy dist/disasm-gui/_internal/coal \
         -name '*.so*' -type f -exec strip --strip-unneeded {} +
fi

# The launcher files go into the bundle, so that the folder (or an archive of it) can be
# installed on its own: ./install-launcher.sh inside it.
mkdir -p dist/disasm-gui/share
cp packaging/disasm-gui.desktop packaging/io.github.disasm_gui.metainfo.xml dist/disasm-gui/share/
cp resources/icons/app.svg dist/disasm-gui/share/disasm-gui.svg
cp resources/icons/app.png dist/disasm-gui/share/disasm-gui.png
cp packaging/install-launcher.sh dist/disasm-gui/
built=$(date +%s)

echo "build: PyInstaller took $(( built - installed )) s"
echo "build: dist/disasm-gui is $(du -sh dist/disasm-gui | cut -f1)" \
     "($(find dist/disasm-gui -type f | wc -l) files); total $(( built - start )) s"
