"""ceilnav.fileio: regular files only, size caps, outputs checked first and written atomically."""

import os
import stat
import struct
import zlib

import pytest

from ceilnav import fileio
from ceilnav.fileio import InputFileError


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "pipe.json"
    os.mkfifo(path)
    return path


def test_read_refuses_what_is_not_a_regular_file(tmp_path, fifo):
    # a FIFO with no writer would block an open() for reading forever: refused from os.stat
    for path, kind in ((fifo, "FIFO"), ("/dev/zero", "device"), (tmp_path, "folder")):
        with pytest.raises(InputFileError, match=kind) as info:
            fileio.read_bytes(path, max_bytes=1000, what="a route map")
        assert str(path) in str(info.value) and "a route map" in str(info.value)
    with pytest.raises(InputFileError, match="No such file"):
        fileio.read_bytes(tmp_path / "missing.json", max_bytes=1000, what="a route map")


def test_read_caps_the_size(tmp_path):
    path = tmp_path / "big.json"
    path.write_bytes(b" " * 2001)
    with pytest.raises(InputFileError, match="larger than"):
        fileio.read_bytes(path, max_bytes=2000, what="a route map")
    assert fileio.read_bytes(path, max_bytes=2001, what="a route map") == b" " * 2001


def test_read_caps_a_file_whose_size_stat_does_not_tell():
    # /proc files report size 0 but have content: the read itself stops at max_bytes + 1
    with pytest.raises(InputFileError, match="larger than"):
        fileio.read_bytes("/proc/self/status", max_bytes=16, what="a status")


def test_read_text_and_json(tmp_path):
    path = tmp_path / "a.json"
    path.write_bytes(b"\xef\xbb\xbf" + b'{"a": [1, 2]}')
    assert fileio.read_json(path, max_bytes=100, what="x") == {"a": [1, 2]}
    path.write_bytes(b'{\n "a": 1,\n}')
    with pytest.raises(InputFileError, match="line 3 column 1"):
        fileio.read_json(path, max_bytes=100, what="x")
    path.write_bytes(b'{"a": NaN}')
    with pytest.raises(InputFileError, match="NaN"):
        fileio.read_json(path, max_bytes=100, what="x")
    path.write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(InputFileError, match="not UTF-8"):
        fileio.read_json(path, max_bytes=100, what="x")


def test_check_writable(tmp_path, fifo):
    assert fileio.check_writable(tmp_path / "new.pdf", what="a PDF") == tmp_path / "new.pdf"
    with pytest.raises(InputFileError, match="is a folder"):
        fileio.check_writable(tmp_path, what="a PDF")
    with pytest.raises(InputFileError, match="is a folder"):
        fileio.check_writable(f"{tmp_path / 'sub'}/", what="a PDF")
    with pytest.raises(InputFileError, match="does not exist"):
        fileio.check_writable(tmp_path / "no" / "x.pdf", what="a PDF")
    with pytest.raises(InputFileError, match="FIFO"):
        fileio.check_writable(fifo, what="a PDF")
    if os.geteuid() != 0:  # root writes anywhere
        ro = tmp_path / "ro.pdf"
        ro.write_bytes(b"x")
        ro.chmod(stat.S_IRUSR)
        with pytest.raises(InputFileError, match="read-only"):
            fileio.check_writable(ro, what="a PDF")


@pytest.mark.parametrize("exc", [KeyboardInterrupt, ValueError, OSError])
def test_atomic_write_keeps_the_earlier_file_on_any_exception(tmp_path, exc):
    path = tmp_path / "out.gif"
    path.write_bytes(b"good")
    with pytest.raises(InputFileError if exc is OSError else exc):
        with fileio.atomic_write(path) as fh:
            fh.write(b"half")
            raise exc("stop")
    assert path.read_bytes() == b"good"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.gif"]


def test_atomic_write_replaces_on_success_and_keeps_the_mode(tmp_path):
    path = tmp_path / "out.txt"
    path.write_text("old")
    path.chmod(0o640)
    with fileio.atomic_write(path, "w") as fh:
        fh.write("new")
    assert path.read_text() == "new"
    assert stat.S_IMODE(path.stat().st_mode) == 0o640
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.txt"]


def _png_header(width, height):
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    chunk = struct.pack(">I", len(ihdr)) + b"IHDR" + ihdr
    return b"\x89PNG\r\n\x1a\n" + chunk + struct.pack(">I", zlib.crc32(b"IHDR" + ihdr))


def test_image_size_from_the_header(tmp_path):
    import cv2
    import numpy as np

    for ext in (".png", ".jpg"):
        path = tmp_path / f"photo{ext}"
        cv2.imwrite(str(path), np.zeros((37, 53, 3), np.uint8))
        assert fileio.image_size(path) == (53, 37)
    huge = tmp_path / "huge.png"
    huge.write_bytes(_png_header(50000, 50000))  # no pixel data: the header alone tells
    assert fileio.image_size(huge) == (50000, 50000)
    other = tmp_path / "photo.bmp"
    other.write_bytes(b"BM" + bytes(60))
    assert fileio.image_size(other) is None
    broken = tmp_path / "broken.jpg"
    broken.write_bytes(b"\xff\xd8\xff\xe0\x00\x10JFIF")
    with pytest.raises(InputFileError, match="JPEG"):
        fileio.image_size(broken)
