"""Reading and writing the user's files: regular files only, size caps, no half-written output.

Every file a user names (a route map, a results file, a photo, an output figure or
PDF) goes through this module:

- :func:`read_bytes`, :func:`read_text`, :func:`read_json` refuse anything but a
  regular file (a FIFO is never opened for reading, so it cannot block; a device
  such as ``/dev/zero`` or a folder is refused from ``os.stat``) and read at most
  ``max_bytes + 1`` bytes, so a file that grows while it is read is refused too;
- :func:`check_writable` refuses, before any long work starts, an output that is a
  folder, sits in a missing or read-only folder, or is an existing read-only file;
- :func:`atomic_write` (an open file) and :func:`atomic_path` (a name, for writers
  that take one) write to a temporary file beside the output and rename it over
  the output only once the writing succeeded: Ctrl-C or a full disk leave an
  earlier good file as it was, and no temporary file behind;
- :func:`image_size` reads a PNG's or JPEG's width and height from its header, so
  that a huge image is refused before it is decoded.

Errors are :class:`InputFileError` (a :class:`ValueError`) whose message names the
file and what was expected. The module imports only the standard library.

>>> import tempfile, os
>>> folder = tempfile.mkdtemp()
>>> path = os.path.join(folder, "a.json")
>>> with atomic_write(path, "w") as fh:
...     _ = fh.write('{"a": 1}')
>>> read_json(path, max_bytes=1024, what="a test file")
{'a': 1}
>>> try:
...     read_bytes(folder, max_bytes=10, what="a test file")
... except InputFileError as exc:
...     print(str(exc).replace(folder, "FOLDER"))
FOLDER: is a folder; expected a test file (a regular file)
"""

from __future__ import annotations

import codecs
import contextlib
import json
import os
import stat
import struct
import sys
import tempfile
from pathlib import Path

__all__ = ["InputFileError", "read_bytes", "read_head", "read_text", "read_json", "atomic_write",
           "atomic_path", "check_writable", "image_size", "captured_stderr", "size_text"]


class InputFileError(ValueError):
    """A file the user named cannot be used: the message names the file and what was expected."""


def size_text(n_bytes: int) -> str:
    """A byte count for messages: ``512 bytes``, ``64 KiB``, ``1 MiB``, ``1.5 GiB``."""
    for unit, shift in (("GiB", 30), ("MiB", 20), ("KiB", 10)):
        if n_bytes >= 1 << shift:
            return f"{n_bytes / (1 << shift):.3g} {unit}"
    return f"{n_bytes} bytes"


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a folder"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _reason(exc: OSError) -> str:
    return exc.strerror or type(exc).__name__


def _open_regular(p: str, what: str) -> tuple[int, int]:
    """``(fd, size)`` of the regular file ``p`` opened for reading (never a FIFO: refused
    from ``os.stat`` before any open, and opened with ``O_NONBLOCK`` against a swap).
    """
    try:
        st = os.stat(p)
    except OSError as exc:
        raise InputFileError(f"{p}: cannot read: {_reason(exc)}; expected {what}") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(f"{p}: is {_kind(st.st_mode)}; expected {what} (a regular file)")
    flags = os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_BINARY", 0)
    try:
        fd = os.open(p, flags)
    except OSError as exc:
        raise InputFileError(f"{p}: cannot read: {_reason(exc)}; expected {what}") from None
    if not stat.S_ISREG(os.fstat(fd).st_mode):  # replaced between stat and open
        os.close(fd)
        raise InputFileError(f"{p}: is not a regular file; expected {what}")
    return fd, st.st_size


def _read_at_most(fd: int, p: str, n_bytes: int, what: str) -> bytes:
    chunks, left = [], n_bytes
    try:
        while left > 0:
            chunk = os.read(fd, min(left, 1 << 20))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
    except OSError as exc:
        raise InputFileError(f"{p}: cannot read: {_reason(exc)}; expected {what}") from None
    finally:
        os.close(fd)
    return b"".join(chunks)


def read_bytes(path, *, max_bytes: int, what: str) -> bytes:
    """The content of the regular file ``path``, at most ``max_bytes`` long.

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    max_bytes : int
        The largest file accepted.
    what : str
        What the file should be, for messages (``"a route map (JSON)"``).

    Raises
    ------
    InputFileError
        If ``path`` is missing, unreadable, not a regular file (a folder, FIFO,
        device or socket: refused from ``os.stat``, a FIFO is never opened for
        reading) or longer than ``max_bytes`` (also when it grows while read:
        at most ``max_bytes + 1`` bytes are read).
    """
    p = os.fspath(path)
    fd, size = _open_regular(p, what)
    if size > max_bytes:
        os.close(fd)
        raise InputFileError(f"{p}: is {size_text(size)}, larger than the "
                             f"{size_text(max_bytes)} accepted for {what}")
    data = _read_at_most(fd, p, max_bytes + 1, what)
    if len(data) > max_bytes:
        raise InputFileError(f"{p}: is larger than the {size_text(max_bytes)} accepted for "
                             f"{what}")
    return data


def read_head(path, n_bytes: int, *, what: str) -> tuple[bytes, int]:
    """The first ``n_bytes`` of the regular file ``path`` and the file's size.

    Raises
    ------
    InputFileError
        As :func:`read_bytes` (without its size cap).
    """
    p = os.fspath(path)
    fd, size = _open_regular(p, what)
    return _read_at_most(fd, p, n_bytes, what), size


def read_text(path, *, max_bytes: int, what: str) -> str:
    """The content of ``path`` as UTF-8 text (a leading byte-order mark dropped).

    Raises
    ------
    InputFileError
        As :func:`read_bytes`, or if the content is not UTF-8 text.
    """
    raw = read_bytes(path, max_bytes=max_bytes, what=what)
    if raw.startswith(codecs.BOM_UTF8):
        raw = raw[len(codecs.BOM_UTF8):]  # UTF-8 with a byte-order mark (Windows editors)
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputFileError(f"{os.fspath(path)}: is not UTF-8 text (byte {exc.start}: "
                             f"{exc.reason}); expected {what}") from None


def read_json(path, *, max_bytes: int, what: str):
    """The JSON value in ``path`` (any JSON type: the caller checks its shape).

    Raises
    ------
    InputFileError
        As :func:`read_text`, or if the text is not JSON (line and column given).
        ``NaN`` and ``Infinity``, which are not JSON, are refused too.
    """
    text = read_text(path, max_bytes=max_bytes, what=what)

    def no_constant(name: str):
        raise ValueError(f"{name} is not a JSON value")

    try:
        return json.loads(text, parse_constant=no_constant)
    except json.JSONDecodeError as exc:
        raise InputFileError(f"{os.fspath(path)}: line {exc.lineno} column {exc.colno}: "
                             f"not valid JSON ({exc.msg}); expected {what}") from None
    except (ValueError, RecursionError) as exc:
        raise InputFileError(f"{os.fspath(path)}: not valid JSON ({exc}); "
                             f"expected {what}") from None


def check_writable(path, *, what: str) -> Path:
    """Check, before any long work, that ``path`` can be written as ``what``; return it.

    Refused: a folder (or a name ending in a separator), a missing or non-writable
    parent folder, an existing file that is not a regular file or is read-only.

    Raises
    ------
    InputFileError
        Naming the path and what was expected.
    """
    text = os.fspath(path)
    p = Path(text)
    if text.endswith(("/", os.sep)) or p.is_dir():
        raise InputFileError(f"{text}: is a folder; expected a file name for {what}")
    folder = p.parent
    if not folder.is_dir():
        raise InputFileError(f"{text}: folder {folder} does not exist; expected {what} in an "
                             f"existing folder")
    try:  # a probe, not os.access: root passes access() on a read-only file system
        fd, probe = tempfile.mkstemp(dir=folder, prefix=f".{p.stem}.", suffix=".probe")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputFileError(f"{text}: folder {folder} is not writable ({_reason(exc)}); "
                             f"expected {what} in a writable folder") from None
    try:
        st = os.stat(p)
    except FileNotFoundError:
        return p
    except OSError as exc:
        raise InputFileError(f"{text}: cannot write: {_reason(exc)}") from None
    if not stat.S_ISREG(st.st_mode):
        raise InputFileError(f"{text}: is {_kind(st.st_mode)}; expected {what} (a regular "
                             f"file or a new name)")
    try:  # opening for writing without O_TRUNC changes nothing; an immutable file refuses
        os.close(os.open(p, os.O_WRONLY | getattr(os, "O_NONBLOCK", 0)))
        writable = os.access(p, os.W_OK)
    except OSError:
        writable = False
    if not writable:
        raise InputFileError(f"{text}: the existing file is read-only; expected {what} that "
                             f"may be replaced")
    return p


@contextlib.contextmanager
def atomic_path(path):
    """A temporary path beside ``path`` to write by name, renamed over ``path`` at the end.

    For writers that take a file name and pick the format from its extension
    (matplotlib's ``savefig`` and animation writers, ``cv2.imwrite``): the temporary
    name ends in ``path``'s extension. ``path`` is replaced (``os.replace``) only
    when the ``with`` block ends without an exception; on any exception,
    ``KeyboardInterrupt`` included, the temporary file is removed and an earlier
    ``path`` is left untouched. A new file gets the usual permissions (``0o666``
    less the umask); an existing file keeps its mode.

    Raises
    ------
    InputFileError
        If the temporary file cannot be made, the writer fails with an
        :class:`OSError` (a full disk) or the rename fails (with the reason).

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "x.txt")
    >>> with atomic_path(p) as tmp:
    ...     _ = tmp.write_text("hello")
    >>> open(p).read()
    'hello'
    """
    target = Path(os.fspath(path))
    try:
        fd, name = tempfile.mkstemp(dir=target.parent, prefix=f".{target.stem}.",
                                    suffix=f".part{target.suffix}")
        os.close(fd)
    except OSError as exc:
        raise InputFileError(f"{target}: cannot write: {_reason(exc)}") from None
    tmp = Path(name)
    try:
        try:
            mode_bits = stat.S_IMODE(os.stat(target).st_mode)
        except OSError:
            umask = os.umask(0)
            os.umask(umask)
            mode_bits = 0o666 & ~umask
        os.chmod(tmp, mode_bits)
        yield tmp
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and not isinstance(exc, InputFileError):
            raise InputFileError(f"{target}: cannot write: {_reason(exc)}") from None
        raise


@contextlib.contextmanager
def atomic_write(path, mode: str = "wb", *, encoding: str | None = None):
    """Write ``path`` through a temporary file in the same folder, renamed over it at the end.

    Yields an open file (``mode`` ``"wb"`` or ``"w"``; text in UTF-8 unless
    ``encoding`` says otherwise); see :func:`atomic_path` for what happens on
    success and on an exception (``KeyboardInterrupt`` included: the earlier
    ``path`` is left untouched, no temporary file stays behind).

    Raises
    ------
    InputFileError
        As :func:`atomic_path`.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "x.txt")
    >>> with atomic_write(p, "w") as fh:
    ...     _ = fh.write("hello")
    >>> open(p).read()
    'hello'
    """
    if mode not in ("wb", "w"):
        raise ValueError(f"atomic_write mode must be 'wb' or 'w', got {mode!r}")
    kwargs = {"encoding": encoding or "utf-8"} if mode == "w" else {}
    with atomic_path(path) as tmp, open(tmp, mode, **kwargs) as fh:
        yield fh


# -- image headers ------------------------------------------------------------------------------
_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"
#: JPEG start-of-frame markers (baseline, progressive, lossless, arithmetic ...), not DHT/JPG/DAC.
_JPEG_SOF = {0xC0, 0xC1, 0xC2, 0xC3, 0xC5, 0xC6, 0xC7, 0xC9, 0xCA, 0xCB, 0xCD, 0xCE, 0xCF}


def image_size(path, *, head_bytes: int = 1 << 20) -> tuple[int, int] | None:
    """``(width, height)`` of a PNG or JPEG from its header, before any decoding.

    Reads the first ``head_bytes`` of the file (a PNG's IHDR chunk comes first; a
    JPEG's frame header follows its metadata segments). Returns None for another
    format, or a JPEG whose frame header lies beyond ``head_bytes`` (the decoder
    then judges it).

    Raises
    ------
    InputFileError
        As :func:`read_head` (missing, a folder, FIFO or device), or if a PNG or
        JPEG header is broken.
    """
    p = os.fspath(path)
    data, size = read_head(path, head_bytes, what="an image (PNG, JPEG, ...)")
    if data.startswith(_PNG_SIGNATURE):
        if len(data) < 24 or data[12:16] != b"IHDR":
            raise InputFileError(f"{p}: broken PNG header (no IHDR chunk); expected a PNG image")
        return struct.unpack(">II", data[16:24])
    if data.startswith(b"\xff\xd8"):
        i = 2
        while i + 4 <= len(data):
            if data[i] != 0xFF:
                break
            marker = data[i + 1]
            if marker == 0xFF:  # fill byte
                i += 1
                continue
            if marker in (0xD8, 0x01) or 0xD0 <= marker <= 0xD7:  # no length field
                i += 2
                continue
            (length,) = struct.unpack(">H", data[i + 2:i + 4])
            if marker in _JPEG_SOF:
                if i + 9 > len(data):
                    break
                height, width = struct.unpack(">HH", data[i + 5:i + 9])
                return width, height
            i += 2 + length
        if i >= len(data) and size > len(data):
            return None  # the frame header is further on: the decoder judges
        raise InputFileError(f"{p}: broken JPEG header (no frame header found); expected a "
                             f"JPEG image")
    return None


@contextlib.contextmanager
def captured_stderr():
    """Capture what C libraries (libpng, libjpeg) print on file descriptor 2.

    Yields a list that, after the ``with`` block, holds the captured text as one
    string (stripped; empty if nothing was printed), for a caller to put into its
    own one-line message instead of leaving a stray line on the terminal.
    """
    out: list[str] = []
    try:
        sys.stderr.flush()
    except (AttributeError, ValueError, OSError):
        pass
    try:
        saved = os.dup(2)
    except OSError:  # no file descriptor 2: nothing to capture
        out.append("")
        yield out
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield out
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            out.append(tmp.read(4096).decode("utf-8", "replace").strip())
