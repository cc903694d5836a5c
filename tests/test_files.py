"""Writing files: an atomic write leaves a file with the mode a plain write would give it."""

from __future__ import annotations

import os
import stat

from piprl.files import write_atomically, write_text_atomically


def test_an_atomic_write_gives_a_new_file_the_usual_mode_and_keeps_an_old_files(tmp_path):
    """Not the temporary file's 0o600: a report or task file written for others to read stays readable."""
    mask = os.umask(0o022)
    try:
        new = tmp_path / "new.json"
        write_text_atomically(new, "{}\n")
        assert stat.S_IMODE(new.stat().st_mode) == 0o644 and new.read_text() == "{}\n"
        private = tmp_path / "private.json"
        private.write_text("old\n")
        private.chmod(0o600)
        write_text_atomically(private, "new\n")
        assert stat.S_IMODE(private.stat().st_mode) == 0o600 and private.read_text() == "new\n"
        assert sorted(p.name for p in tmp_path.iterdir()) == ["new.json", "private.json"]  # no temporaries left
        # the checkpoints' way (NAME.tmp, the old file kept as NAME.prev) follows the same rule
        ckpt = tmp_path / "checkpoint.pt"
        write_atomically(ckpt, lambda f: f.write(b"1"), keep_previous=True)
        assert stat.S_IMODE(ckpt.stat().st_mode) == 0o644
        ckpt.chmod(0o600)
        write_atomically(ckpt, lambda f: f.write(b"2"), keep_previous=True)
        assert stat.S_IMODE(ckpt.stat().st_mode) == 0o600 and ckpt.read_bytes() == b"2"
        assert (tmp_path / "checkpoint.prev.pt").read_bytes() == b"1"
    finally:
        os.umask(mask)
