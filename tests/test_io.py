import os
import stat
import subprocess
import sys

import pytest

from payloadctl._io import write_text, write_with


def test_atomic_write_has_normal_permissions(tmp_path):
    p = tmp_path / "a.txt"
    write_text(p, "hello")
    assert p.read_text() == "hello"
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(p.stat().st_mode) == 0o666 & ~umask


def test_failed_write_leaves_nothing_and_keeps_the_old_file(tmp_path):
    p = tmp_path / "b.txt"
    write_text(p, "old")

    def boom(tmp):
        tmp.write_text("half")
        raise RuntimeError("disk full")

    with pytest.raises(RuntimeError):
        write_with(p, boom)
    assert p.read_text() == "old"
    assert sorted(x.name for x in tmp_path.iterdir()) == ["b.txt"]


def test_cli_survives_a_closed_pipe():
    code = "import sys; from payloadctl.cli import main; sys.exit(main(['list']))"
    with subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE) as p:
        p.stdout.close()  # the reader goes away before the command writes
        err = p.stderr.read().decode()
        p.wait(timeout=60)
    assert err == ""
