"""The pty and symlink of the bare-MCU simulator and the fault proxy (`fuzzydrive_sim.ptylink`)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
import serial

from fuzzydrive_sim.ptylink import RawPty, make_link, remove_link


def test_bytes_cross_the_raw_pty_unchanged_and_the_link_names_it(tmp_path: Path) -> None:
    link = tmp_path / "robot"
    pty = RawPty(link)
    try:
        assert os.readlink(link) == pty.path
        with serial.serial_for_url(str(link), timeout=1.0) as port:
            every_byte = bytes(range(256))  # raw: no echo, no CR/LF mapping, no signals
            port.write(every_byte)
            got = b""
            while len(got) < 256:
                got += os.read(pty.master, 256)
            assert got == every_byte
            os.write(pty.master, b"\x00\r\n\x03")
            assert port.read(4) == b"\x00\r\n\x03"
    finally:
        pty.close()
    assert not link.is_symlink()


def test_a_link_never_replaces_a_file(tmp_path: Path) -> None:
    precious = tmp_path / "notes.txt"
    precious.write_text("keep me")
    with pytest.raises(FileExistsError, match="not a symlink"):
        RawPty(precious)
    assert precious.read_text() == "keep me"


def test_an_old_link_is_replaced_and_someone_elses_is_left(tmp_path: Path) -> None:
    link = tmp_path / "robot"
    link.symlink_to("/dev/pts/stale")
    make_link(link, "/dev/pts/mine")
    assert os.readlink(link) == "/dev/pts/mine"
    remove_link(link, "/dev/pts/other")  # another simulator took the name since
    assert os.readlink(link) == "/dev/pts/mine"
    remove_link(link, "/dev/pts/mine")
    assert not link.is_symlink()
