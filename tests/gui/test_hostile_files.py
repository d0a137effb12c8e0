"""Issue 16 in the app: a bad file opens as problems (never an exception), an autosave that
cannot be written says so once, an unreadable autosave is named and not offered again, and
the edits of a process killed with SIGKILL are offered back exactly once."""

import signal
import subprocess
import sys
import textwrap

from disasm_gui.app.main import offer_recovery
from disasm_gui.app.recovery import RecoveryStore
from disasm_gui.core.product.paths import products_dir
from disasm_gui.core.product.productfile import load_product

MINIMAL = (products_dir() / "minimal.yaml").read_text()


def test_open_path_reports_a_bad_calibration_and_a_merge_key(make_window, tmp_path, prompter):
    (tmp_path / "cam.yaml").write_bytes(bytes(range(256)))
    (tmp_path / "cal.yaml").write_text(MINIMAL + "camera: {calibration: cam.yaml}\n")
    (tmp_path / "merge.yaml").write_text(MINIMAL.replace(
        "  - {id: gripper, name: Parallel gripper, change_cost: 2.0}",
        "  - &g {id: gripper, name: Parallel gripper, change_cost: 2.0}\n  - {<<: *g, id: g2}"))
    w = make_window(None)
    for name, where in (("cal.yaml", "camera.calibration"), ("merge.yaml", "tools[2]")):
        w.open_path(str(tmp_path / name), ask=False)  # no exception: the file opens with its problems
        shown = [p.path for p in w.problems_panel.model.problems()]
        reported = [p.path for _t, _i, problems in prompter.problem_reports for p in problems]
        assert any(p.startswith(where) for p in shown + reported), (shown, reported)


def test_autosave_into_an_unwritable_folder_says_so_once(make_window, tmp_path):
    (tmp_path / "blocker").write_text("a file where the folder should be")
    store = RecoveryStore(tmp_path / "blocker" / "recovery")
    w = make_window(products_dir() / "minimal.yaml", recovery=store)
    w.tree_model.setData(w.tree_model.index_for_id("board", 1), "Main board")
    w.autosave_timer.stop()
    assert w.autosave() is None  # no exception
    first = w.statusBar().currentMessage()
    assert "Autosave" in first and str(tmp_path / "blocker" / "recovery") in first
    w.statusBar().clearMessage()
    assert w.autosave() is None
    assert w.statusBar().currentMessage() == ""  # not again at every tick


def test_an_unreadable_autosave_is_named_and_not_offered_again(make_window, tmp_path, prompter, orphan):
    store = RecoveryStore(tmp_path / "rec")
    product = load_product(products_dir() / "minimal.yaml")
    store.write(product, str(products_dir() / "minimal.yaml"))
    text_path = next(store.directory.glob("*.yaml"))
    text_path.write_text(text_path.read_text()[:120])  # truncated
    orphan(store)
    w = make_window(None, recovery=None)
    assert not offer_recovery(w, store)
    title, intro, problems = prompter.problem_reports[-1]
    assert str(text_path) in intro and "not be offered again" in intro
    assert problems and all(p.file == str(text_path) for p in problems)
    assert store.pending() == []  # the next start does not ask again
    assert (store.directory / (text_path.name + ".unreadable")).exists()  # kept for the user


KILLED = textwrap.dedent("""
    import sys, time
    from disasm_gui.app.recovery import RecoveryStore
    from disasm_gui.core.product.productfile import load_product
    product = load_product(sys.argv[2])
    product.components[0].name = "Edited before the crash"
    RecoveryStore(sys.argv[1]).write(product, sys.argv[2])
    print("saved", flush=True)
    time.sleep(60)
""")


def test_recovery_after_a_real_kill_9_offers_the_edits_once(make_window, tmp_path, prompter):
    original = tmp_path / "box.yaml"
    original.write_text(MINIMAL)
    store = RecoveryStore(tmp_path / "rec")
    proc = subprocess.Popen([sys.executable, "-c", KILLED, str(store.directory), str(original)],
                            stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "saved"
    assert store.pending() == []  # alive: not a crash yet
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    [rec] = store.pending()
    w = make_window(None, recovery=store)
    assert offer_recovery(w, store)
    assert w.document.product.components[0].name == "Edited before the crash"
    assert w.document.path == str(original) and w.isWindowModified()
    assert original.read_text() == MINIMAL
    w.autosave_timer.stop()
    w.recovery = None  # this window's own autosave is not a crash
    assert [r for r in store.pending() if r.pid == rec.pid] == []  # offered once
    assert prompter.asked_recover == [rec]
