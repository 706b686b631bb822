"""One registry of figure generators, written to ``figures/`` by ``python -m ceilnav figures``.

Each chapter of the package has a module in this package (``figures/kinematics.py``,
...) whose functions are decorated with :func:`register`. A generator is deterministic
(any randomness comes from a fixed seed inside it) and returns a
:class:`matplotlib.figure.Figure`; it never shows or saves. It takes no arguments, or
only the keyword ``data_dir`` (see below). The notebooks call the same generators, so
the README's pictures are the notebooks' pictures.

Results files
-------------
Figures whose study is long (the two design charts' Monte Carlo, the recognition
sweeps, the rejection experiment) never run it: they draw the study's committed
results file, ``figures/data/<study>.json`` (:mod:`ceilnav.results`), and take the
keyword ``data_dir`` to read another folder's. ``python -m ceilnav figures
--recompute NAME`` re-runs a study and rewrites its file; :func:`studies_of` says
which files a figure reads.

What "identical" means
----------------------
:func:`generate` renders every figure under one fixed style (matplotlib's defaults,
then :func:`ceilnav.plotting.set_style`, whatever the user's ``matplotlibrc``), with
matplotlib's bundled DejaVu Sans, a fixed dpi and no version strings in the PNG
metadata. Image panels still pass through OpenCV (warps, blurs, noise), whose SIMD
paths differ between CPUs and releases by a grey level or a sub-pixel shift. So a
freshly rendered figure counts as *identical* to the file already in ``out_dir`` when
both have the same pixel size, fewer than :data:`TOLERANCE` ``.max_share_differing``
(0.5 %) of their pixels differ at all, and fewer than ``.max_share_strong`` (0.01 %)
differ by more than ``.strong_grey_levels`` (8 of 255) in any channel; the file is
then left untouched ("unchanged"), otherwise it is rewritten ("updated").

Measured on the package's figures: OpenCV with its SIMD paths switched off
(``cv2.setUseOptimized(False)``) changes ``landmarks_pipeline`` in 0.07 % of its pixels
by at most 1 grey level, ``guidance_mission_snapshots`` in 0.05 % by at most 3, and
``guidance_mission_path`` (the path moves by a fraction of a pixel) in 0.12 %, of which
0.008 % strongly; one changed digit in a title (``kinematics_frames``) changes 0.016 %
strongly, so it counts as a change.

Examples
--------
>>> from ceilnav import figures
>>> "kinematics_frames" in figures.names()
True
"""

from __future__ import annotations

import importlib
import inspect
import io
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..fileio import atomic_write

__all__ = [
    "FigureSpec",
    "Tolerance",
    "ImageDifference",
    "Written",
    "TOLERANCE",
    "DPI",
    "register",
    "names",
    "get",
    "make",
    "studies_of",
    "render_png",
    "image_difference",
    "generate",
]

#: Resolution of every written PNG (dots per inch).
DPI = 110


@dataclass(frozen=True)
class Tolerance:
    """When two renders of a figure count as identical (see the module docstring).

    Attributes
    ----------
    max_share_differing : float
        Largest share of pixels that may differ at all (0.005: 0.5 %).
    strong_grey_levels : int
        A pixel differs *strongly* when some channel differs by more than this (of 255).
    max_share_strong : float
        Largest share of pixels that may differ strongly (1e-4: 0.01 %, e.g. the
        antialiased edge of a marker or bar top moved by a fraction of a pixel).
    """

    max_share_differing: float = 0.005
    strong_grey_levels: int = 8
    max_share_strong: float = 1e-4


#: The tolerance of :func:`generate` and of the figure test.
TOLERANCE = Tolerance()


class ImageDifference(NamedTuple):
    """Pixel statistics of two images (see :func:`image_difference`)."""

    same_size: bool
    n_pixels: int
    n_differing: int
    n_strong: int
    max_grey_levels: int
    tolerance: Tolerance

    @property
    def identical(self) -> bool:
        """True when the images agree within :attr:`tolerance`."""
        t = self.tolerance
        return (self.same_size
                and self.n_differing <= t.max_share_differing * self.n_pixels
                and self.n_strong <= t.max_share_strong * self.n_pixels)


class Written(NamedTuple):
    """One figure handled by :func:`generate`: its name, file and what happened to it.

    ``status`` is ``"new"`` (no file before), ``"updated"`` (rewritten: it differed
    beyond :data:`TOLERANCE`) or ``"unchanged"`` (identical within it; left untouched).
    """

    name: str
    path: Path
    status: str


@dataclass(frozen=True)
class FigureSpec:
    """A registered figure: its file stem, generator and one-line caption."""

    name: str
    func: Callable
    caption: str
    module: str


_REGISTRY: dict[str, FigureSpec] = {}
_LOADED = False


def register(name: str, caption: str = "") -> Callable[[Callable], Callable]:
    """Register ``func`` as the generator of ``figures/<name>.png``.

    Raises
    ------
    ValueError
        If ``name`` is not a plain file stem or is registered twice.
    """
    if not name or not name.replace("_", "").replace("-", "").isalnum():
        raise ValueError(
            f"figure name must be a file stem of letters, digits, _ or -, got {name!r}"
        )

    def deco(func: Callable) -> Callable:
        if name in _REGISTRY and _REGISTRY[name].func.__qualname__ != func.__qualname__:
            raise ValueError(f"figure {name!r} is registered twice")
        doc = (func.__doc__ or "").strip().splitlines()
        text = caption or (doc[0] if doc else name)
        _REGISTRY[name] = FigureSpec(name, func, text, func.__module__)
        return func

    return deco


def _load() -> None:
    global _LOADED
    if _LOADED:
        return
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        importlib.import_module(f"{__name__}.{info.name}")
    _LOADED = True


def names() -> list[str]:
    """Names of all registered figures, in chapter order."""
    _load()
    return list(_REGISTRY)


def get(name: str) -> FigureSpec:
    """The :class:`FigureSpec` of a registered figure.

    Raises
    ------
    KeyError
        If no figure of that name is registered (the message lists the names).
    """
    _load()
    try:
        return _REGISTRY[name]
    except KeyError:
        raise KeyError(f"no figure named {name!r}; registered: {', '.join(_REGISTRY)}") from None


def make(name: str, data_dir=None):
    """Build one registered figure and return the :class:`matplotlib.figure.Figure`.

    Parameters
    ----------
    name : str
    data_dir : str or Path, optional
        Folder of the results files the figure reads (default: the committed
        ``figures/data/``); ignored by figures that read none.
    """
    func = get(name).func
    if data_dir is not None and "data_dir" in inspect.signature(func).parameters:
        return func(data_dir=data_dir)
    return func()


def studies_of(name: str) -> tuple[str, ...]:
    """The studies (:mod:`ceilnav.results`) whose results files figure ``name`` draws."""
    from ..results import studies

    fig = get(name).name
    return tuple(s.name for s in studies().values() if fig in s.figures)


def _decode(png: bytes) -> np.ndarray:
    """RGBA uint8 array of PNG bytes."""
    from PIL import Image

    with Image.open(io.BytesIO(png)) as im:
        return np.asarray(im.convert("RGBA"))


def image_difference(a, b, tolerance: Tolerance = TOLERANCE) -> ImageDifference:
    """Compare two images (PNG bytes, paths or uint8 arrays) pixel by pixel.

    Returns
    -------
    ImageDifference
        ``identical`` says whether they agree within ``tolerance``.
    """
    imgs = []
    for x in (a, b):
        if isinstance(x, (str, Path)):
            x = Path(x).read_bytes()
        imgs.append(_decode(x) if isinstance(x, bytes) else np.asarray(x, np.uint8))
    x, y = imgs
    if x.shape != y.shape:
        return ImageDifference(False, int(np.prod(x.shape[:2])), 0, 0, 255, tolerance)
    d = np.abs(x.astype(np.int16) - y.astype(np.int16)).max(axis=-1)
    return ImageDifference(True, int(d.size), int(np.count_nonzero(d)),
                           int(np.count_nonzero(d > tolerance.strong_grey_levels)),
                           int(d.max(initial=0)), tolerance)


def render_png(name: str, data_dir=None) -> bytes:
    """PNG bytes of one registered figure, under the fixed style of :func:`generate`.

    The style is matplotlib's defaults (whatever ``matplotlibrc`` says, so the
    bundled DejaVu Sans) followed by :func:`ceilnav.plotting.set_style`; the PNG
    carries no ``Software`` entry, so the bytes do not name library versions.
    ``data_dir`` is passed to :func:`make`.
    """
    import matplotlib as mpl
    import matplotlib.pyplot as plt

    from ..plotting import set_style

    with mpl.rc_context():
        mpl.rcdefaults()
        set_style()
        fig = make(name, data_dir=data_dir)
        try:
            buf = io.BytesIO()
            fig.savefig(buf, format="png", dpi=DPI, metadata={"Software": None})
        finally:
            plt.close(fig)
    return buf.getvalue()


def _same_image(png: bytes, path: Path, tolerance: Tolerance) -> bool:
    """``image_difference(png, path).identical``; False for a file that is no image (a
    corrupt or truncated PNG is replaced, not reported as a write error).
    """
    try:
        return image_difference(png, path, tolerance).identical
    except (OSError, ValueError, SyntaxError):  # PIL: UnidentifiedImageError, truncated data
        return False


def generate(out_dir: str | Path = "figures", only: list[str] | None = None,
             tolerance: Tolerance = TOLERANCE, data_dir=None) -> list[Written]:
    """Render registered figures and write those that changed into ``out_dir``.

    A figure whose file already exists and is identical within ``tolerance``
    (module docstring, :func:`image_difference`) is left untouched, so running
    ``python -m ceilnav figures`` on another machine does not modify the checkout
    through a grey level of OpenCV's or the rasteriser's rounding.

    Parameters
    ----------
    out_dir : str or Path
        Folder to write into (created if missing).
    only : list of str, optional
        Names to make; all registered figures by default.
    tolerance : Tolerance
        When a new render counts as the file already there.
    data_dir : str or Path, optional
        Folder of the results files (default: the committed ``figures/data/``).

    Returns
    -------
    list of Written
        One per figure, in order, with its status ``"new"``, ``"updated"`` or
        ``"unchanged"``.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)  # no windows while writing files (as before)
    todo = names() if not only else [get(n).name for n in only]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    done = []
    for name in todo:
        png = render_png(name, data_dir=data_dir)
        path = out / f"{name}.png"
        if not path.exists():
            status = "new"
        elif path.read_bytes() == png or _same_image(png, path, tolerance):
            status = "unchanged"
        else:
            status = "updated"
        if status != "unchanged":
            with atomic_write(path) as fh:  # an interrupted run leaves the old file whole
                fh.write(png)
        done.append(Written(name, path, status))
    return done
