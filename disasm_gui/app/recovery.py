"""Autosave files for crash recovery.

While a document has unsaved changes the main window writes it now and then to
``<dir>/<key>.yaml`` (the product text) with ``<key>.json`` beside it (the file it belongs
to, when it was written, the writing process). A clean save or a normal close deletes both.
Whatever is left at the next start, from a process that is no longer running, was left by a
crash and is offered back.
"""

from __future__ import annotations

import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Optional

from ..core.product import files
from ..core.product.productfile import MAX_FILE_BYTES, atomic_write_text, dump_product_text


@dataclass
class Recovery:
    text_path: Path
    meta_path: Path
    original: Optional[str]  # the product file the autosave belongs to (None: never saved)
    written: float  # time.time() of the autosave
    pid: int

    def when(self) -> str:
        return time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(self.written))

    def text(self) -> str:
        return self.text_path.read_text(encoding="utf-8")

    def raw(self) -> bytes:
        """The autosave's bytes (at most a product file's size limit); OSError/ValueError."""
        return files.read_bytes(self.text_path, MAX_FILE_BYTES, "autosave")


class RecoveryStore:
    def __init__(self, directory):
        self.directory = Path(directory)
        self.failure = None  # why the last autosave failed (None after a success)
        self._failure_told = False

    def _key(self, original: Optional[str]) -> str:
        """One autosave per file and process (two windows on one file do not collide)."""
        if original:
            digest = hashlib.sha1(os.path.abspath(original).encode("utf-8")).hexdigest()[:12]
            return f"{Path(original).stem}-{digest}-{os.getpid()}"
        return f"untitled-{os.getpid()}"

    def write(self, product, original: Optional[str]):
        """Autosave a product; returns the file written, or None when it cannot be written
        (a read-only or full folder): ``failure`` then says why, and ``take_failure`` hands
        that message out once until an autosave succeeds again."""
        key = self._key(original)
        text_path = self.directory / f"{key}.yaml"
        try:
            self.directory.mkdir(parents=True, exist_ok=True)
            atomic_write_text(text_path, dump_product_text(product))
            meta = {"original": original, "written": time.time(), "pid": os.getpid()}
            atomic_write_text(self.directory / f"{key}.json", json.dumps(meta))
        except OSError as exc:
            why = getattr(exc, "why", None) or exc.strerror or str(exc)
            self.failure = f"Autosave is not working: cannot write into {self.directory}: {why}"
            return None
        self.failure = None
        self._failure_told = False
        return text_path

    def take_failure(self) -> Optional[str]:
        """The autosave failure message the first time it is asked for, then None."""
        if self.failure is None or self._failure_told:
            return None
        self._failure_told = True
        return self.failure

    def set_aside(self, rec: "Recovery") -> Optional[Path]:
        """Keep an autosave that cannot be read as ``<name>.unreadable`` (never offered
        again) and drop its record; returns where it is kept (None if it is gone)."""
        kept = rec.text_path.with_suffix(".yaml.unreadable")
        try:
            os.replace(rec.text_path, kept)
        except OSError:
            kept = None
        try:
            rec.meta_path.unlink()
        except OSError:
            pass
        return kept

    def remove(self, original: Optional[str]) -> None:
        key = self._key(original)
        for suffix in (".yaml", ".json"):
            try:
                (self.directory / f"{key}{suffix}").unlink()
            except OSError:  # gone already, or a folder that cannot be there
                pass

    def discard(self, rec: Recovery) -> None:
        for p in (rec.text_path, rec.meta_path):
            try:
                p.unlink()
            except OSError:
                pass

    def pending(self) -> list:
        """Autosaves left by processes that are gone (crashed), newest first."""
        out = []
        if not self.directory.is_dir():
            return out
        for meta_path in self.directory.glob("*.json"):
            text_path = meta_path.with_suffix(".yaml")
            try:
                meta = json.loads(meta_path.read_text(encoding="utf-8"))
                rec = Recovery(text_path, meta_path, meta.get("original"), float(meta["written"]), int(meta["pid"]))
            except (OSError, ValueError, KeyError, TypeError):
                continue
            if text_path.is_file() and not files.pid_alive(rec.pid):
                out.append(rec)
        return sorted(out, key=lambda r: -r.written)
