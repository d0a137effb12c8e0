#!/usr/bin/env bash
# Install (or remove) the desktop launcher of a built disasm-gui bundle for the current user.
#
#     bash install-launcher.sh [--uninstall] [BUNDLE_DIR]
#
# BUNDLE_DIR is the bundle folder (the one holding the programs disasm-gui and disasm). By
# default: the folder this script is in, when it is the copy that packaging/build.sh puts
# into the bundle, else dist/disasm-gui of the source tree. The launcher points at the bundle
# where it is: move the folder first (e.g. to ~/.local/opt/disasm-gui), then run this.
#
# Writes under ${XDG_DATA_HOME:-~/.local/share}:
#     applications/disasm-gui.desktop              Exec = the bundle's disasm-gui
#     icons/hicolor/scalable/apps/disasm-gui.svg
#     icons/hicolor/256x256/apps/disasm-gui.png
#     metainfo/io.github.disasm_gui.metainfo.xml
# and links ~/.local/bin/disasm-gui and ~/.local/bin/disasm to the bundle's programs.
# --uninstall removes exactly these.
set -euo pipefail

uninstall=0
bundle=""
for arg in "$@"; do
    case "$arg" in
        --uninstall) uninstall=1 ;;
        -h|--help) sed -n '2,17p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        -*) echo "install-launcher: unknown option $arg (see --help)" >&2; exit 2 ;;
        *) bundle=$arg ;;
    esac
done

data=${XDG_DATA_HOME:-$HOME/.local/share}
bin=$HOME/.local/bin
desktop=$data/applications/disasm-gui.desktop
svg=$data/icons/hicolor/scalable/apps/disasm-gui.svg
png=$data/icons/hicolor/256x256/apps/disasm-gui.png
metainfo=$data/metainfo/io.github.disasm_gui.metainfo.xml

refresh_caches() {
    if command -v update-desktop-database >/dev/null 2>&1; then
        update-desktop-database -q "$data/applications" 2>/dev/null || true
    fi
    if command -v gtk-update-icon-cache >/dev/null 2>&1 && [ -f "$data/icons/hicolor/index.theme" ]; then
        gtk-update-icon-cache -q -t "$data/icons/hicolor" 2>/dev/null || true
    fi
}

if [ "$uninstall" -eq 1 ]; then
    rm -f "$desktop" "$svg" "$png" "$metainfo"
    for prog in disasm-gui disasm; do
        if [ -L "$bin/$prog" ]; then rm -f "$bin/$prog"; fi
    done
    refresh_caches
    echo "install-launcher: removed the disasm-gui launcher, icons, metadata and links"
    exit 0
fi

here=$(cd "$(dirname "$0")" && pwd)
if [ -z "$bundle" ]; then
    if [ -x "$here/disasm-gui" ]; then
        bundle=$here
    else
        bundle=$here/../dist/disasm-gui
    fi
fi
if [ ! -x "$bundle/disasm-gui" ] || [ ! -x "$bundle/disasm" ] || [ ! -d "$bundle/share" ]; then
    echo "install-launcher: $bundle is not a built bundle (no disasm-gui, disasm and share/ in it);" \
         "build one with: bash packaging/build.sh" >&2
    exit 2
fi
bundle=$(cd "$bundle" && pwd)
case "$bundle" in
    *[\"\`\$\\]*)
        echo "install-launcher: the bundle path '$bundle' holds a character (\" \` \$ \\) that" \
             "a launcher cannot quote; move the bundle to a plainer path" >&2
        exit 2 ;;
esac

mkdir -p "$(dirname "$desktop")" "$(dirname "$svg")" "$(dirname "$png")" "$(dirname "$metainfo")" "$bin"
# The launcher with Exec and TryExec naming the bundle's program (quoted: paths may hold spaces).
sed -e "s|^Exec=disasm-gui |Exec=\"$bundle/disasm-gui\" |" \
    -e "s|^TryExec=disasm-gui\$|TryExec=$bundle/disasm-gui|" \
    "$bundle/share/disasm-gui.desktop" >"$desktop.tmp"
mv "$desktop.tmp" "$desktop"
install -m 644 "$bundle/share/disasm-gui.svg" "$svg"
install -m 644 "$bundle/share/disasm-gui.png" "$png"
install -m 644 "$bundle/share/io.github.disasm_gui.metainfo.xml" "$metainfo"
ln -sfn "$bundle/disasm-gui" "$bin/disasm-gui"
ln -sfn "$bundle/disasm" "$bin/disasm"
refresh_caches

echo "install-launcher: installed the disasm-gui launcher for $bundle"
echo "    $desktop"
echo "    $svg, $png"
echo "    $metainfo"
echo "    $bin/disasm-gui, $bin/disasm (links)"
case ":$PATH:" in
    *":$bin:"*) ;;
    *) echo "install-launcher: $bin is not on your PATH; add it to run disasm from a terminal" ;;
esac
