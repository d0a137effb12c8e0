# -*- mode: python; coding: utf-8 -*-
"""PyInstaller spec of the disasm-gui desktop bundle (one folder, two programs).

    dist/disasm-gui/disasm-gui    the Qt app (disasm_gui.app.main:main)
    dist/disasm-gui/disasm        the command line (disasm_gui.cli:program)
    dist/disasm-gui/_internal/    Python, the libraries, resources/ and products/

Both programs share one COLLECT, so the libraries are in the folder once. Build it with
``bash packaging/build.sh`` (it installs the pinned PyInstaller and runs this file).

What PyInstaller does not find on its own and this file adds:
- resources/ and products/ at the bundle's data root (disasm_gui/core/product/paths.py looks there
  through sys._MEIPASS);
- the package metadata of disasm-gui, so ``--version`` reads the installed version;
- Pinocchio, eigenpy and coal as hidden imports. They come from cmeel wheels: the Python
  packages sit in site-packages/cmeel.prefix/lib/pythonX.Y/site-packages, which cmeel.pth
  puts on sys.path (so PyInstaller, run by the environment's Python, finds them), and their
  shared libraries (libpinocchio_*, libeigenpy, libcoal, boost, urdfdom, assimp, octomap)
  in cmeel.prefix/lib. The extension modules name those through a RUNPATH
  ($ORIGIN/../../../../lib), which PyInstaller's dependency analysis follows: it collects
  them under _internal/cmeel.prefix/lib/ with links at the top of _internal/, where the
  frozen programs look for libraries. Listing them here again would ship them twice;
- QtSvg, for the SVG icon engine and image plugin (the icons are SVG files). PyInstaller's
  Qt hooks collect the platform plugins; the build stops if xcb (desktops) or offscreen (CI,
  --screenshot) is not among them.
Qt modules the app does not use, test or optional packages, and numba (which the frozen
programs would never use) are excluded to keep the bundle small.
"""

import importlib.util
import sys
from pathlib import Path

from PyInstaller.utils.hooks import copy_metadata

ROOT = Path(SPECPATH).resolve().parent  # SPECPATH: the folder of this file (packaging/)
HERE = ROOT / "packaging"

# --- the build environment must hold what the programs import -------------------------------
REQUIRED = ["disasm_gui", "pinocchio", "eigenpy", "coal", "cv2", "numpy", "yaml", "PySide6", "pyqtgraph",
            "OpenGL"]
missing = [name for name in REQUIRED if importlib.util.find_spec(name) is None]
if missing:
    raise SystemExit(f"disasm.spec: not importable in {sys.prefix}: {', '.join(missing)} "
                     "(install the project into this environment: pip install -e '.[bundle]')")

# --- data ------------------------------------------------------------------------------------
datas = [
    (str(ROOT / "resources"), "resources"),
    (str(ROOT / "products"), "products"),
]
datas += copy_metadata("disasm-gui")

# --- what to leave out -------------------------------------------------------------------------
QT_UNUSED = [
    "PySide6." + name
    for name in (
        "QtQml", "QtQuick", "QtQuick3D", "QtQuickControls2", "QtQuickTest", "QtQuickWidgets",
        "Qt3DAnimation", "Qt3DCore", "Qt3DExtras", "Qt3DInput", "Qt3DLogic", "Qt3DRender",
        "QtWebEngineCore", "QtWebEngineWidgets", "QtWebEngineQuick", "QtWebChannel",
        "QtWebSockets", "QtWebView", "QtCharts", "QtDataVisualization", "QtGraphs",
        "QtGraphsWidgets", "QtMultimedia", "QtMultimediaWidgets", "QtPdf", "QtPdfWidgets",
        "QtDesigner", "QtUiTools", "QtHelp", "QtSql", "QtBluetooth", "QtNfc",
        "QtPositioning", "QtLocation", "QtSensors", "QtSerialPort", "QtSerialBus",
        "QtRemoteObjects", "QtScxml", "QtStateMachine", "QtTextToSpeech", "QtSpatialAudio",
        "QtHttpServer", "QtNetworkAuth", "QtConcurrent", "QtXml", "QtTest", "QtAxContainer",
    )
]
NOT_SHIPPED = [
    "tkinter", "_tkinter", "matplotlib", "IPython", "pytest", "_pytest", "hypothesis",
    "pytestqt", "jsonschema", "scipy", "pandas", "PyQt5", "PyQt6", "PySide2",
    "pinocchio.visualize", "coal.viewer", "hppfcl.viewer",
    # numba and LLVM (~190 MB): a run never compiles a kernel and a frozen app has no
    # process to fill numba's cache with (core/numbacache.py), so the bundle runs the numpy
    # loops and the planner's Python DPs (the same results, as the tests check)
    "numba", "llvmlite", "pyqtgraph.functions_numba",
]
# The command line never imports Qt.
NO_QT = ["PySide6", "shiboken6", "pyqtgraph", "OpenGL"]

# Imported by compiled code or through cmeel's path, which the import analysis may not see.
HIDDEN = ["pinocchio", "eigenpy", "coal", "cv2", "yaml", "numpy"]

gui = Analysis(
    [str(HERE / "entry_disasm_gui.py")],
    pathex=[str(ROOT)],
    datas=datas,
    hiddenimports=HIDDEN + ["PySide6.QtSvg", "pyqtgraph.opengl", "OpenGL.GL"],  # the 3D view
    excludes=QT_UNUSED + NOT_SHIPPED,
)
cli = Analysis(
    [str(HERE / "entry_disasm.py")],
    pathex=[str(ROOT)],
    datas=datas,
    hiddenimports=HIDDEN,
    excludes=QT_UNUSED + NOT_SHIPPED + NO_QT,
)

collected = {Path(dest).name for dest, _, _ in gui.binaries}
for plugin in ("libqxcb.so", "libqoffscreen.so", "libqsvg.so", "libqsvgicon.so"):
    if plugin not in collected:
        raise SystemExit(f"disasm.spec: the Qt plugin {plugin} was not collected")

gui_pyz = PYZ(gui.pure)
cli_pyz = PYZ(cli.pure)

gui_exe = EXE(
    gui_pyz,
    gui.scripts,
    [],
    exclude_binaries=True,
    name="disasm-gui",
    debug=False,
    strip=False,
    upx=False,
    console=False,
)
cli_exe = EXE(
    cli_pyz,
    cli.scripts,
    [],
    exclude_binaries=True,
    name="disasm",
    debug=False,
    strip=False,
    upx=False,
    console=True,
)

coll = COLLECT(
    gui_exe,
    gui.binaries,
    gui.datas,
    cli_exe,
    cli.binaries,
    cli.datas,
    strip=False,
    upx=False,
    name="disasm-gui",
)
