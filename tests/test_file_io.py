"""core/product/files.py: reading only regular files of a bounded size, and writing that
replaces only regular files (atomically, mode kept, symlink followed) and leaves nothing
behind — with kill -9 during saves and a full disk (issue 16)."""

import errno
import os
import signal
import stat
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

from disasm_gui.core.product import files
from disasm_gui.core.product.problems import ProductError
from disasm_gui.core.product.productfile import load_product, save_product

ROOT = Path(__file__).resolve().parents[1]
IS_ROOT = os.geteuid() == 0


def test_read_refuses_fifo_folder_and_large_files_before_reading(tmp_path):
    os.mkfifo(tmp_path / "fifo")  # opening it would block: it must not be opened
    with pytest.raises(files.InputFileError, match="FIFO"):
        files.read_bytes(tmp_path / "fifo", 100)
    with pytest.raises(files.InputFileError, match="folder"):
        files.read_bytes(tmp_path, 100)
    (tmp_path / "big").write_bytes(b"x" * 101)
    with pytest.raises(files.InputFileError, match="over"):
        files.read_bytes(tmp_path / "big", 100)
    assert files.read_bytes(tmp_path / "big", 101) == b"x" * 101


@pytest.mark.skipif(not IS_ROOT, reason="mknod needs root")
def test_read_refuses_a_device(tmp_path):
    zero = tmp_path / "zero"
    os.mknod(zero, stat.S_IFCHR | 0o666, os.makedev(1, 5))
    with pytest.raises(files.InputFileError, match="device"):
        files.read_bytes(zero, 1 << 20)


def test_new_file_follows_the_umask_and_an_existing_one_keeps_its_mode(tmp_path):
    old = os.umask(0o027)
    try:
        files.write_text(tmp_path / "new.txt", "a")
        assert stat.S_IMODE(os.stat(tmp_path / "new.txt").st_mode) == 0o640
    finally:
        os.umask(old)
    p = tmp_path / "kept.txt"
    p.write_text("old")
    os.chmod(p, 0o664)
    files.write_text(p, "new")
    assert p.read_text() == "new" and stat.S_IMODE(os.stat(p).st_mode) == 0o664


def test_a_symlink_is_followed_and_stays_a_link(tmp_path):
    (tmp_path / "real.yaml").write_text("old")
    os.chmod(tmp_path / "real.yaml", 0o660)
    os.symlink("real.yaml", tmp_path / "link.yaml")
    files.write_text(tmp_path / "link.yaml", "new")
    assert os.path.islink(tmp_path / "link.yaml")
    assert (tmp_path / "real.yaml").read_text() == "new"
    assert stat.S_IMODE(os.stat(tmp_path / "real.yaml").st_mode) == 0o660


def test_a_fifo_is_written_into_not_replaced(tmp_path):
    fifo = tmp_path / "fifo"
    os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(open(fifo).read()))
    reader.start()
    files.write_text(fifo, "through the pipe\n")
    reader.join(5)
    assert got == ["through the pipe\n"] and stat.S_ISFIFO(os.lstat(fifo).st_mode)


@pytest.mark.skipif(not IS_ROOT, reason="mknod needs root")
def test_devices_are_written_directly(tmp_path):
    null = tmp_path / "null"
    os.mknod(null, stat.S_IFCHR | 0o666, os.makedev(1, 3))
    files.write_text(null, "gone")
    assert stat.S_ISCHR(os.lstat(null).st_mode) and os.lstat(null).st_rdev == os.makedev(1, 3)
    full = tmp_path / "full"
    os.mknod(full, stat.S_IFCHR | 0o666, os.makedev(1, 7))
    with pytest.raises(files.OutputError, match="no space left"):
        files.write_text(full, "x" * 10000)
    assert stat.S_ISCHR(os.lstat(full).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["full", "null"]


def test_a_folder_is_refused_and_nothing_is_left(tmp_path):
    (tmp_path / "out").mkdir()
    with pytest.raises(files.OutputError, match="folder"):
        files.check_writable(tmp_path / "out")
    with pytest.raises(files.OutputError, match="folder"):
        files.write_text(tmp_path / "out", "x")
    assert list((tmp_path / "out").iterdir()) == [] and sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_check_writable_names_a_missing_folder(tmp_path):
    with pytest.raises(files.OutputError, match="does not exist"):
        files.check_writable(tmp_path / "nope" / "x.json")
    files.check_writable(tmp_path / "x.json")  # fine: nothing is created
    assert list(tmp_path.iterdir()) == []


def test_full_disk_keeps_the_old_file_with_a_clear_message(tmp_path, monkeypatch):
    p = tmp_path / "box.yaml"
    p.write_text("old content")
    real_write = os.write

    def write(fd, data):
        if fd > 2:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(fd, data)

    monkeypatch.setattr(files.os, "write", write)
    product = load_product(ROOT / "products" / "minimal.yaml")
    with pytest.raises(ProductError) as err:
        save_product(product, p)
    assert "no space left" in str(err.value) and "unchanged" in str(err.value)
    assert p.read_text() == "old content"
    assert [x.name for x in tmp_path.iterdir()] == ["box.yaml"]


def test_a_killed_writers_temporary_is_cleaned_by_the_next_write(tmp_path):
    dead = subprocess.Popen(["true"])
    dead.wait()
    stale = tmp_path / f".plan.json.{dead.pid}{files.TMP_SUFFIX}"
    stale.write_text("half")
    live = tmp_path / f".plan.json.{os.getpid()}{files.TMP_SUFFIX}x"  # not our shape: left alone
    live.write_text("other")
    files.write_text(tmp_path / "other.json", "{}")
    assert not stale.exists() and live.exists()


SAVER = textwrap.dedent("""
    import sys
    from disasm_gui.core.product.generate import generate_product
    from disasm_gui.core.product.productfile import atomic_write_text, dump_product_text
    path = sys.argv[1]
    texts = [dump_product_text(generate_product(200, seed)) for seed in (1, 2)]
    print("ready", flush=True)
    i = 0
    while True:
        atomic_write_text(path, texts[i % 2])  # what save_product writes with
        i += 1
""")


def test_kill_9_during_saves_leaves_one_complete_version(tmp_path):
    """A process saving two versions of a large product in a loop is killed with SIGKILL
    at random moments: the file is always one complete version, never a mix or a stub,
    and the next write clears the temporary the killed writer left."""
    from disasm_gui.core.product.generate import generate_product
    from disasm_gui.core.product.productfile import dump_product_text

    versions = {dump_product_text(generate_product(200, seed)) for seed in (1, 2)}
    target = tmp_path / "p.yaml"
    target.write_text(next(iter(versions)))
    script = tmp_path / "saver.py"
    script.write_text(SAVER)
    rng = __import__("random").Random(7)
    for _ in range(10):
        proc = subprocess.Popen([sys.executable, str(script), str(target)], stdout=subprocess.PIPE, text=True)
        assert proc.stdout.readline().strip() == "ready"
        time.sleep(rng.uniform(0.0, 0.4))
        proc.send_signal(signal.SIGKILL)
        proc.wait()
        assert target.read_text() in versions
    files.write_text(tmp_path / "another.txt", "x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["another.txt", "p.yaml", "saver.py"]
