"""The 3D scene tab of the main window in a real X server: it follows the playback's
slider, a click on an item selects it in the product tree, a tree selection highlights it."""

import numpy as np
from PySide6.QtCore import QPoint, QSettings, Qt

from disasm_gui.app.mainwindow import MainWindow
from disasm_gui.app.recovery import RecoveryStore
from disasm_gui.core.product.paths import products_dir


def test_the_3d_tab_follows_the_playback_and_picks_into_the_tree(qtbot, tmp_path):
    w = MainWindow(settings=QSettings(str(tmp_path / "s.ini"), QSettings.IniFormat),
                   recovery=RecoveryStore(tmp_path / "recovery"), servo_costs=False)
    qtbot.addWidget(w)
    assert w.open_path(products_dir() / "desktop_pc.yaml", ask=False)
    w.resize(1600, 1000)
    w.show()
    qtbot.waitExposed(w)
    pp = w.plan_panels
    scene3d = pp.scene3d
    assert scene3d.available, scene3d.reason
    w.tabs.setCurrentWidget(scene3d)
    pp.view.show_trajectory("ram1", "gripper")
    qtbot.waitUntil(lambda: pp.servo.traj is not None, timeout=60000)
    assert scene3d.traj is pp.servo.traj and scene3d.scene.item == "ram1"
    pp.servo.transport.slider.setValue(40)
    assert scene3d.k == 40
    np.testing.assert_allclose(scene3d.scene.camera_poses[40], pp.servo.traj.camera_poses[40], atol=1e-9)

    # the side cover lies on top of the PC (z = 0.16 m): seen from above, a click on its
    # centre picks it and selects it in the tree and the inspector
    scene3d.set_view("top")
    qtbot.wait(50)
    centre = w.document.product.component("side_cover").pose.matrix()[:3, 3]
    x, y = scene3d.project(centre)
    qtbot.mouseClick(scene3d.view, Qt.LeftButton, pos=QPoint(int(round(x)), int(round(y))))
    assert w.tree_model.id_at(w.tree.currentIndex()) == "side_cover"
    assert w.inspector.item_id == "side_cover"
    assert scene3d.selected == "side_cover"
    # and the other way: the tree's selection is the view's highlight
    w.select("ram2")
    assert scene3d.selected == "ram2"
    w.close()
