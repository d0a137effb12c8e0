"""The window's layout: versioned saved state, a restored layout that does not fit is reset,
View › Reset layout, the first window sized from the screen, dock sizes, minimums, a
scrolling inspector, grabbable splitters, plan tables that show the union."""

from PySide6.QtCore import QRect, Qt
from PySide6.QtWidgets import QSplitter, QStyle

from disasm_gui.app.plansteps import UNION_COLUMN, UNION_MAX_WIDTH, union_text
from disasm_gui.app.servoplots import PLOT_MIN_HEIGHTS
from disasm_gui.app.windowstate import LAYOUT_VERSION, dock_size, first_geometry, layout_problems
from disasm_gui.core.product.paths import products_dir

DESKTOP = products_dir() / "desktop_pc.yaml"


def test_first_geometry_is_most_of_the_screen_centred():
    assert first_geometry(QRect(0, 0, 1920, 1200)) == QRect(96, 60, 1728, 1080)
    assert first_geometry(QRect(0, 0, 1366, 768)).size().toTuple() == (1229, 720)  # 90 % of 1366, at least 720 high
    small = first_geometry(QRect(10, 20, 1000, 700))  # never bigger than the screen
    assert small == QRect(10, 20, 1000, 700)


def test_a_first_window_takes_its_size_from_the_screen(make_window):
    w = make_window(DESKTOP)
    expected = first_geometry(w.screen().availableGeometry()).size().expandedTo(w.minimumSizeHint())
    assert w.size() == expected


def test_dock_sizes_follow_the_window(make_window, qtbot):
    w = make_window(DESKTOP, plan_panels=True)
    w.resize(1728, 1080)
    qtbot.wait(50)
    w._default_dock_sizes()
    qtbot.wait(50)
    assert abs(w.tree_dock.width() - dock_size(0.19, 300, 1728)) <= 2
    assert w.inspector_dock.width() >= w.inspector.comfortable_width() - 2
    servo = w.plan_panels.servo
    dock = servo.parentWidget()
    assert abs(dock.height() - max(dock_size(0.36, 330, 1080), dock.minimumSizeHint().height())) <= 2
    assert servo.plots.height() >= sum(PLOT_MIN_HEIGHTS)
    # the tree's Name column is on screen, not pushed off to the right
    header = w.tree.header()
    assert header.sectionViewportPosition(1) + 40 < w.tree.viewport().width()


def test_the_inspector_scrolls_instead_of_clipping(window, qtbot):
    assert window.inspector.horizontalScrollBarPolicy() == Qt.ScrollBarAsNeeded
    window.resizeDocks([window.inspector_dock], [230], Qt.Horizontal)
    qtbot.wait(50)
    body = window.inspector.widget()
    if body.minimumSizeHint().width() > window.inspector.viewport().width():
        assert window.inspector.horizontalScrollBar().isVisible()
    assert body.width() >= body.minimumSizeHint().width()


def test_splitters_and_dock_separators_can_be_grabbed(make_window):
    w = make_window(DESKTOP, plan_panels=True)
    splitters = w.findChildren(QSplitter)
    assert splitters and all(s.handleWidth() >= 6 for s in splitters)
    assert w.style().pixelMetric(QStyle.PM_DockWidgetSeparatorExtent, None, w) >= 6


def test_a_state_saved_by_another_layout_version_is_dropped(make_window, settings, qtbot):
    w = make_window(DESKTOP)
    w.inspector_dock.setFloating(True)
    settings.setValue("geometry", w.saveGeometry())
    settings.setValue("windowState", w.saveState(LAYOUT_VERSION - 1))  # as an older window saved it
    settings.setValue("layoutVersion", LAYOUT_VERSION - 1)
    w.inspector_dock.setFloating(False)
    w2 = make_window(DESKTOP)
    qtbot.wait(50)
    assert not w2.inspector_dock.isFloating()
    assert w2.dockWidgetArea(w2.inspector_dock) == Qt.RightDockWidgetArea


def test_the_layout_comes_back_as_it_was_left(make_window, settings, qtbot):
    w = make_window(DESKTOP, plan_panels=True)
    w.tree_dock.hide()
    w.close()
    w2 = make_window(DESKTOP, plan_panels=True)
    qtbot.wait(50)
    assert not w2.tree_dock.isVisible() and w2.plan_panels.servo.parentWidget().isVisible()


def test_a_layout_with_a_dock_over_the_menu_bar_is_reset(make_window, qtbot):
    """The bug once seen after a maximized quit: the servo dock drawn at (0, 0) as a small box
    over the menu bar and the toolbar. The check finds it and the reset lays it out again."""
    w = make_window(DESKTOP, plan_panels=True)
    qtbot.wait(50)
    assert layout_problems(w) == []
    servo_dock = w.plan_panels.servo.parentWidget()
    servo_dock.setGeometry(0, 0, 380, 100)  # outside the main window's layout
    problems = layout_problems(w)
    assert any("Servo playback lies over the menu bar" in p for p in problems)
    assert w._check_layout() == problems
    qtbot.wait(50)
    assert layout_problems(w) == []
    assert servo_dock.geometry().top() > w.toolbar.geometry().bottom()
    assert "did not fit" in w.statusBar().currentMessage()


def test_reset_layout_puts_every_panel_back(make_window, qtbot):
    w = make_window(DESKTOP, plan_panels=True)
    servo_dock = w.plan_panels.servo.parentWidget()
    w.tree_dock.hide()
    w.inspector_dock.setFloating(True)
    w.addDockWidget(Qt.LeftDockWidgetArea, servo_dock)
    w.toolbar.hide()
    w.act_reset_layout.trigger()
    qtbot.wait(50)
    for dock, area in ((w.tree_dock, Qt.LeftDockWidgetArea), (w.inspector_dock, Qt.RightDockWidgetArea),
                       (servo_dock, Qt.BottomDockWidgetArea)):
        assert dock.isVisible() and not dock.isFloating() and w.dockWidgetArea(dock) == area
    assert w.toolbar.isVisible()
    assert w.tree_dock.width() >= w.tree.minimumWidth()


def test_plan_tables_show_the_union_at_any_width(make_window, qtbot):
    w = make_window(DESKTOP, plan_panels=True)
    view = w.plan_panels.view
    view.bar.servo_check.setChecked(False)
    w.tabs.setCurrentWidget(view)
    with qtbot.waitSignal(view.planned, timeout=30000):
        view.run("ram1")
    pane = view.panes["optimal"]
    fm = pane.table.fontMetrics()
    widest = max(fm.horizontalAdvance(union_text(s)) for s in view.plan("optimal").steps)
    for size in ((1200, 800), (1920, 1200)):
        w.resize(*size)
        qtbot.wait(50)
        assert pane.table.columnWidth(UNION_COLUMN) >= min(widest, UNION_MAX_WIDTH)
    row = next(r for r, (_st, s, _i) in enumerate(pane.model.rows) if s.union is not None)
    step = pane.model.rows[row][1]
    assert union_text(step) in pane.model.index(row, UNION_COLUMN).data(Qt.ToolTipRole)  # elided: the tip has it
