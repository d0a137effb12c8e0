"""Every command has one QAction; no two actions share a key (Qt fires neither on an
ambiguous shortcut); the keyboard-shortcut list and About."""

from PySide6.QtGui import QAction, QKeySequence

from disasm_gui import __version__
from disasm_gui.app.actions import about_text, shortcut_rows
from disasm_gui.core.product.paths import products_dir

DESKTOP = products_dir() / "desktop_pc.yaml"


def _keys(act):
    return [k.toString(QKeySequence.PortableText) for k in act.shortcuts() if not k.isEmpty()]


def test_no_two_actions_of_the_window_share_a_shortcut(make_window):
    window = make_window(DESKTOP, plan_panels=True)  # with every panel and its menu
    owners = {}
    for act in window.findChildren(QAction):
        for key in _keys(act):
            owners.setdefault(key, set()).add(act)
    clashes = {k: sorted(a.text() for a in acts) for k, acts in owners.items() if len(acts) > 1}
    assert clashes == {}
    # the walk saw the actions it is about
    assert "Ctrl+Shift+S" in owners and window.act_save_as in owners["Ctrl+Shift+S"]
    assert window.act_add_subassembly.shortcut().toString() != window.act_save_as.shortcut().toString()


def test_standard_commands_use_the_platforms_keys(window):
    standard = {window.act_delete: QKeySequence.Delete, window.act_shortcuts: QKeySequence.HelpContents}
    for act, key in standard.items():
        assert act.shortcuts() == QKeySequence.keyBindings(key), act.text()


def test_the_shortcut_list_has_every_menu_shortcut(make_window):
    window = make_window(DESKTOP, plan_panels=True)
    in_menus = []

    def walk(menu):
        for act in menu.actions():
            if act.menu() is not None:
                walk(act.menu())
            elif _keys(act):
                in_menus.append((act.text().replace("&", ""), act.shortcut().toString(QKeySequence.NativeText)))

    for top in window.menuBar().actions():
        walk(top.menu())
    rows = shortcut_rows(window)
    assert sorted((r[1], r[2].split(", ")[0]) for r in rows) == sorted(in_menus)
    assert ("Edit", "Add union…", QKeySequence("Ctrl+Shift+U").toString(QKeySequence.NativeText)) in rows
    assert any(r[0] == "Plan" and r[1] == "Plan the target" for r in rows)


def test_about_names_the_version():
    assert __version__ in about_text()
