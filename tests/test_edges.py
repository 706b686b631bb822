"""The edges a new user finds, each through ``python -m ceilnav`` in a subprocess: one line on
stderr, the right exit status, no traceback, nothing half-written, and no long work before
a refusal.

Every run has a timeout, so a regression (a FIFO that blocks, a study that hangs) fails
instead of hanging the suite. Faults the machine cannot stage for a test (a full disk) are
injected in the subprocess by a wrapper that patches one call and then runs the package
exactly as ``python -m ceilnav`` does (``runpy``).
"""

import json
import os
import signal
import struct
import subprocess
import sys
import time
import zlib
from pathlib import Path

import pytest

from ceilnav.routemap import MAX_MAP_BYTES, shipped_map_path

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX files (FIFOs, devices)")


def ceilnav(*args, timeout=120, wrapper=None):
    """``python -m ceilnav ARGS`` (or the same through ``wrapper`` code run first)."""
    if wrapper is None:
        cmd = [sys.executable, "-m", "ceilnav", *map(str, args)]
    else:
        code = wrapper + "\nimport runpy, sys\nsys.argv = ['ceilnav', *sys.argv[1:]]\n" \
                         "runpy.run_module('ceilnav', run_name='__main__', alter_sys=True)\n"
        cmd = [sys.executable, "-c", code, *map(str, args)]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)


def one_error(res, rc, *needles, command):
    """rc as expected, exactly one stderr line ``ceilnav <command>: ...``, no traceback."""
    assert res.returncode == rc, (res.returncode, res.stderr)
    assert "Traceback" not in res.stderr
    lines = res.stderr.splitlines()
    assert len(lines) == 1, lines
    assert lines[0].startswith(f"ceilnav {command}: "), lines[0]
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def no_temporary_files(folder: Path):
    return [p.name for p in folder.iterdir() if ".part" in p.name or p.name.startswith(".")]


@pytest.fixture
def fifo(tmp_path):
    path = tmp_path / "pipe.json"
    os.mkfifo(path)
    return path


@pytest.fixture
def read_only(tmp_path):
    """Make an existing file read-only for whoever runs the tests: immutable for root (who
    writes through permission bits), permission bits for anyone else."""
    made = []

    def make(path: Path) -> Path:
        path.write_bytes(b"earlier")
        if os.geteuid() == 0:
            try:
                subprocess.run(["chattr", "+i", str(path)], check=True, capture_output=True)
            except (OSError, subprocess.CalledProcessError):
                pytest.skip("running as root on a file system without immutable files: "
                            "no file is read-only for root here")
            made.append(path)
        else:
            path.chmod(0o444)
        return path

    yield make
    for path in made:
        subprocess.run(["chattr", "-i", str(path)], check=False, capture_output=True)


# -- files that are not regular files, or too large ----------------------------------------------
@pytest.mark.parametrize("args, command", [
    (["route-table", "--map", "{}"], "route-table"),
    (["mission", "--map", "{}"], "mission"),
    (["ekf-chart", "--from", "{}"], "ekf-chart"),
    (["check-ceiling", "{}"], "check-ceiling"),
])
def test_a_fifo_is_refused_at_once(fifo, args, command):
    res = ceilnav(*[a.format(fifo) for a in args], timeout=60)  # it used to block forever
    one_error(res, 2, str(fifo), "FIFO", command=command)


def test_route_map_load_refuses_a_fifo(fifo):
    code = ("import sys\nfrom ceilnav.routemap import MapError, RouteMap\n"
            "try:\n    RouteMap.load(sys.argv[1])\nexcept MapError as exc:\n    print(exc)\n")
    res = subprocess.run([sys.executable, "-c", code, str(fifo)], capture_output=True,
                         text=True, timeout=60)
    assert res.returncode == 0 and "FIFO" in res.stdout and str(fifo) in res.stdout


@pytest.mark.parametrize("args, command", [
    (["route-table", "--map", "/dev/zero"], "route-table"),
    (["mission", "--map", "/dev/zero"], "mission"),
    (["ekf-chart", "--from", "/dev/zero"], "ekf-chart"),
    (["check-ceiling", "/dev/zero"], "check-ceiling"),
])
def test_a_device_is_refused(args, command):
    one_error(ceilnav(*args, timeout=60), 2, "/dev/zero: is a device", command=command)


@pytest.mark.parametrize("flag, command, cap", [
    ("--map", "route-table", MAX_MAP_BYTES),
    ("--from", "ekf-chart", None),
])
def test_a_file_over_its_cap_is_refused(tmp_path, flag, command, cap):
    from ceilnav.results import MAX_RESULTS_BYTES

    big = tmp_path / "big.json"
    with open(big, "wb") as fh:  # sparse: the size is what counts, not the disk used
        fh.truncate((cap or MAX_RESULTS_BYTES) + 1)
    one_error(ceilnav(command, flag, big, timeout=60), 2, "larger than the", command=command)


# -- ekf-chart: results files and outputs ----------------------------------------------------------
DATA = Path(__file__).resolve().parents[1] / "figures" / "data"


def results():
    """The committed results file of the per-method design chart (an input to ``--from``)."""
    return json.loads((DATA / "estimation_method_chart.json").read_text())


def test_ekf_chart_reads_a_good_results_file(tmp_path):
    good = tmp_path / "good.json"
    good.write_text(json.dumps(results()))
    res = ceilnav("ekf-chart", "--from", good)
    assert res.returncode == 0 and res.stderr == "" and "| paper |" in res.stdout


def _without(key):
    data = results()
    del data["records"][key]
    return data


@pytest.mark.parametrize("text, needle", [
    ("[1, 2]", "got list"),
    ("{}", "missing key 'sizes'"),
    ("null", "got NoneType"),
    (json.dumps(_without("sweeps")), "records: missing key 'sweeps'"),
    (json.dumps({**results(), "records": {**results()["records"], "sweep_trials": "many"}}),
     "records.sweep_trials: expected a whole number"),
    (json.dumps(results()).replace('"confidence": 0.95', '"confidence": NaN'), "NaN"),
    (json.dumps({**results(), "study": "recognition_blur"}), "expected 'estimation_method_chart'"),
    ("{\n  \"size\": \n}", "line 3 column 1"),
], ids=["list", "empty", "null", "no-sweeps", "trials-many", "required-NaN", "other-study",
        "malformed"])
def test_ekf_chart_refuses_a_bad_results_file(tmp_path, text, needle):
    bad = tmp_path / "bad.json"
    bad.write_text(text)
    one_error(ceilnav("ekf-chart", "--from", bad), 2, str(bad), needle, command="ekf-chart")


def test_ekf_chart_refuses_the_paper_map_and_a_binary_file(tmp_path):
    one_error(ceilnav("ekf-chart", "--from", shipped_map_path("paper")), 2, "missing key",
              command="ekf-chart")
    binary = tmp_path / "results.json"
    binary.write_bytes(bytes(range(256)))
    one_error(ceilnav("ekf-chart", "--from", binary), 2, "not UTF-8", command="ekf-chart")


@pytest.mark.parametrize("args, needle", [
    (["--write", "{tmp}"], "is a folder"),
    (["--write", "{tmp}/"], "is a folder"),
    (["--write", "{tmp}/missing/r.json"], "does not exist"),
    (["--write", "{ro}"], "read-only"),
    (["--from", "{good}", "--write", "{tmp}/r.json"], "give one or the other"),
    (["--from", "{good}", "--size", "full"], "give one or the other"),
    (["--workers", "0"], "--workers"),
])
def test_ekf_chart_checks_its_arguments_before_the_study(tmp_path, read_only, args, needle):
    good = tmp_path / "good.json"
    good.write_text(json.dumps(results()))
    ro = read_only(tmp_path / "ro.json")
    argv = [a.format(tmp=tmp_path, ro=ro, good=good) for a in args]
    res = ceilnav("ekf-chart", *argv, timeout=60)  # the study would take 30 s and more
    one_error(res, 2, needle, command="ekf-chart")
    assert res.stdout == "" and ro.read_bytes() == b"earlier"


# -- check-ceiling's photo and plot ----------------------------------------------------------------
def png_header(width, height):
    ihdr = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)
    return (b"\x89PNG\r\n\x1a\n" + struct.pack(">I", 13) + b"IHDR" + ihdr
            + struct.pack(">I", zlib.crc32(b"IHDR" + ihdr)))


@pytest.fixture
def photo(tmp_path):
    import cv2
    import numpy as np

    path = tmp_path / "ceiling.png"
    rng = np.random.default_rng(0)
    cv2.imwrite(str(path), rng.integers(150, 255, (240, 320, 3), dtype=np.uint8))
    return path


def test_a_huge_photo_is_refused_from_its_header(tmp_path):
    huge = tmp_path / "huge.png"
    huge.write_bytes(png_header(50000, 50000))  # decoding it would need 7.5 GB
    one_error(ceilnav("check-ceiling", huge, timeout=60), 2, "50000 x 50000 pixels",
              command="check-ceiling")


def test_broken_photos_are_one_line_with_no_stray_decoder_lines(tmp_path, photo):
    good = photo.read_bytes()
    corrupt = tmp_path / "corrupt.png"
    corrupt.write_bytes(good[:80] + b"garbage" * 20)
    one_error(ceilnav("check-ceiling", corrupt), 2, "cannot be read as an image",
              command="check-ceiling")
    import cv2
    import numpy as np

    jpeg = tmp_path / "cut.jpg"
    ok, data = cv2.imencode(".jpg", np.full((200, 200, 3), 128, np.uint8))
    jpeg.write_bytes(data.tobytes()[: len(data) // 2])  # libjpeg: "Premature end of JPEG file"
    res = ceilnav("check-ceiling", jpeg)
    assert "Traceback" not in res.stderr
    assert all(line.startswith("ceilnav check-ceiling: ") for line in res.stderr.splitlines())


@pytest.mark.parametrize("args, needle", [
    (["--symbols", "AAA"], "A given more than once"),
    (["--symbols", "a"], "--symbols must be characters of"),
    (["--plot", "{tmp}/"], "ceiling-check.png"),
    (["--plot", "{ro}"], "read-only"),
])
def test_check_ceiling_checks_its_arguments_first(tmp_path, photo, read_only, args, needle):
    ro = read_only(tmp_path / "ro.png")
    argv = [a.format(tmp=tmp_path, ro=ro) for a in args]
    res = ceilnav("check-ceiling", photo, *argv, timeout=60)
    line = one_error(res, 2, needle, command="check-ceiling")
    assert "mission.png" not in line and res.stdout == ""


FAIL_IMWRITE = """
import os, cv2
def imwrite(path, image, *args):  # what libpng does on a full disk: a partial file, a line
    with open(path, "wb") as fh:
        fh.write(b"\\x89PNG partial")
    os.write(2, b"libpng error: Write Error\\n")
    return False
cv2.imwrite = imwrite
"""


def test_check_ceiling_plot_on_a_full_disk(tmp_path, photo):
    out = tmp_path / "plot.png"
    out.write_bytes(b"earlier good plot")
    res = ceilnav("check-ceiling", photo, "--views", "4", "--plot", out, wrapper=FAIL_IMWRITE)
    one_error(res, 2, "--plot", "cannot write", "libpng error: Write Error",
              command="check-ceiling")
    assert out.read_bytes() == b"earlier good plot" and no_temporary_files(tmp_path) == []


# -- mission outputs -----------------------------------------------------------------------------
def test_mission_pdf_onto_a_read_only_file_is_refused_before_the_run(tmp_path, read_only):
    ro = read_only(tmp_path / "path.pdf")
    res = ceilnav("mission", "--plot", ro, timeout=60)
    one_error(res, 2, "--plot", "read-only", command="mission")
    assert res.stdout == "" and ro.read_bytes() == b"earlier"


FULL_DISK_SAVEFIG = """
import errno, matplotlib.figure
def savefig(self, fname, *args, **kwargs):  # the disk fills up half-way through
    with open(fname, "wb") as fh:
        fh.write(b"%PDF-1.4 partial")
    raise OSError(errno.ENOSPC, "No space left on device")
matplotlib.figure.Figure.savefig = savefig
"""


def test_mission_plot_on_a_full_disk(tmp_path):
    out = tmp_path / "path.pdf"
    out.write_bytes(b"earlier good plot")
    res = ceilnav("mission", "--map", "corridor", "--from", "A", "--to", "B", "--no-progress",
                  "--plot", out, wrapper=FULL_DISK_SAVEFIG)
    one_error(res, 2, "--plot", "No space left on device", command="mission")
    assert out.read_bytes() == b"earlier good plot" and no_temporary_files(tmp_path) == []


def test_payload_kg_needs_an_offset():
    one_error(ceilnav("mission", "--sim", "physics", "--payload-kg", "5", timeout=60), 2,
              "--payload-kg needs --payload-offset", command="mission")


# -- Ctrl-C while an output is written -------------------------------------------------------
#: Holds the writer after its third page or frame (as a slow machine would) and says so by
#: making the file named by ``CEILNAV_TEST_HELD``; the test interrupts only then, so the
#: interrupt always lands in the middle of the output, never after it, and in Python's own
#: sleep. (One CI run's Ctrl-C, sent as soon as the temporary GIF existed, was lost: the run
#: went on into the hold and past the test's timeout, with nothing on stderr. 46 repeats
#: under load did not lose one again, so where it went is not known (a compiled library's
#: call that clears Python errors would do it). A user presses Ctrl-C again; the test is of
#: what one Ctrl-C does once it reaches Python.)
SLOW_WRITER = """
import os
import signal
import time
# Ctrl-C raises KeyboardInterrupt even where the test run's parent ignores SIGINT (a shell
# starts background jobs so, and a child inherits it): the test is of the CLI, not the shell
signal.signal(signal.SIGINT, signal.default_int_handler)
from matplotlib.animation import PillowWriter
from matplotlib.backends.backend_pdf import PdfPages

def slowed(write):
    count = [0]
    def wrapper(*args, **kwargs):
        write(*args, **kwargs)
        count[0] += 1
        if count[0] == 3:
            open(os.environ["CEILNAV_TEST_HELD"], "w").close()
            time.sleep(120)
    return wrapper

PdfPages.savefig = slowed(PdfPages.savefig)
PillowWriter.grab_frame = slowed(PillowWriter.grab_frame)
"""


def interrupt_while_writing(args, out: Path, held: Path, timeout_s: float = 240.0):
    """Run ``python -m ceilnav ARGS`` (its writer slowed) and SIGINT it once the writer is
    held after its third page or frame (``held``, outside ``out``'s folder, then exists).

    The test fails if ``out`` itself was being overwritten by then, or if the run ended
    before the hold.
    """
    earlier = out.read_bytes()
    code = SLOW_WRITER + "\nimport runpy, sys\nsys.argv = ['ceilnav', *sys.argv[1:]]\n" \
                         "runpy.run_module('ceilnav', run_name='__main__', alter_sys=True)\n"
    proc = subprocess.Popen([sys.executable, "-c", code, *map(str, args)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "CEILNAV_TEST_HELD": str(held)})
    try:
        end = time.monotonic() + timeout_s
        while not held.exists():
            assert proc.poll() is None, ("finished before the hold", proc.communicate())
            assert time.monotonic() < end, "the writer never reached its third page or frame"
            time.sleep(0.02)
        assert any(p.name.endswith(f".part{out.suffix}") for p in out.parent.iterdir()), \
            "no temporary output while the writer is held"
        assert out.read_bytes() == earlier, "the output itself is being overwritten"
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
    return subprocess.CompletedProcess(args, proc.returncode, out, err)


@pytest.mark.parametrize("args, name", [
    (["print-landmarks", "{out}"], "cards.pdf"),
    (["mission", "--map", "corridor", "--from", "A", "--to", "C", "--no-progress",
      "--animate", "{out}"], "run.gif"),
], ids=["pdf", "gif"])
def test_ctrl_c_leaves_an_earlier_output_untouched(tmp_path, args, name):
    (tmp_path / "out").mkdir()
    out = tmp_path / "out" / name
    out.write_bytes(b"earlier good output")
    res = interrupt_while_writing([a.format(out=out) for a in args], out, tmp_path / "held")
    one_error(res, 130, "interrupted", command=args[0])
    assert out.read_bytes() == b"earlier good output"
    assert no_temporary_files(out.parent) == []


# -- messages --------------------------------------------------------------------------------------
def test_floor_errors_name_the_file_and_the_line_once(tmp_path):
    m = {"landmarks": [{"symbol": "K", "x_m": 0.0, "y_m": 0.0, "phi_deg": 10},
                       {"symbol": "P", "x_m": 1.6, "y_m": 0.0, "phi_deg": 200}],
         "links": [["K", "P"]],
         "floor": {"zones": [{"polygon_m": [[0, 0], [1, 0], [1, 1]], "surface": "wet"},
                             {"polygon_m": [[0, 0], [1, 0], [1, 1]], "surface": "lava"}]}}
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(m, indent=1))
    line = one_error(ceilnav("route-table", "--map", path, timeout=60), 2, command="route-table")
    lines = path.read_text().splitlines()
    zone_line = [i + 1 for i, t in enumerate(lines) if t.strip() == "{"][-1]  # zones[1]
    assert f"{path}, line {zone_line}: floor.zones[1].surface: unknown surface 'lava'" in line
    assert line.count(str(path)) == 1 and line.count("floor.zones[1]") == 1


def test_print_landmarks_symbols_name_the_flag(tmp_path):
    line = one_error(ceilnav("print-landmarks", tmp_path / "c.pdf", "--symbols", "abc",
                             timeout=60), 2, "--symbols abc", command="print-landmarks")
    assert "SYMBOLS" not in line


@pytest.mark.parametrize("polygon", [
    [[0, 0], [1, 1], [1, 0], [0, 1]],          # a symmetric bow tie: zero signed area
    [[0, 0], [2, 2], [2, 0], [0, 1]],          # a lopsided one: a signed area, still crossed
    [[0, 0], [4, 0], [4, 4], [2, 0], [0, 4]],  # a vertex touching an edge
], ids=["bow-tie", "lopsided-bow-tie", "touching"])
def test_a_self_intersecting_floor_zone_is_refused_alike(tmp_path, polygon):
    m = {"landmarks": [{"symbol": "K", "x_m": 0.0, "y_m": 0.0, "phi_deg": 10},
                       {"symbol": "P", "x_m": 1.6, "y_m": 0.0, "phi_deg": 200}],
         "links": [["K", "P"]],
         "floor": {"zones": [{"polygon_m": polygon, "surface": "wet"}]}}
    path = tmp_path / "zone.json"
    path.write_text(json.dumps(m))
    one_error(ceilnav("route-table", "--map", path, timeout=60), 2, str(path),
              "floor.zones[0].polygon_m: edges", "expected a simple polygon",
              command="route-table")


def test_a_corrupt_figure_already_in_out_is_replaced(tmp_path):
    (tmp_path / "kinematics_wheels.png").write_bytes(b"\x89PNG not really")
    res = ceilnav("figures", "--out", tmp_path, "--only", "kinematics_wheels", "--no-progress")
    assert res.returncode == 0 and res.stderr == "", res.stderr
    assert res.stdout.split()[0] == "updated"
    assert (tmp_path / "kinematics_wheels.png").read_bytes().startswith(b"\x89PNG\r\n\x1a\n")
