"""One registry of figure generators, written to ``figures/`` by ``python -m ceilnav figures``.

Each chapter of the package has a module in this package (``figures/kinematics.py``,
...) whose functions are decorated with :func:`register`. A generator takes no
arguments, is deterministic (any randomness comes from a fixed seed inside it) and
returns a :class:`matplotlib.figure.Figure`; it never shows or saves. The notebooks
call the same generators, so the README's pictures are the notebooks' pictures.

Examples
--------
>>> from ceilnav import figures
>>> "kinematics_frames" in figures.names()
True
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

__all__ = ["FigureSpec", "register", "names", "get", "make", "generate"]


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


def make(name: str):
    """Build one registered figure and return the :class:`matplotlib.figure.Figure`."""
    return get(name).func()


def generate(out_dir: str | Path = "figures", only: list[str] | None = None, dpi: int = 110):
    """Write registered figures as PNG files into ``out_dir``; return the paths written.

    Parameters
    ----------
    out_dir : str or Path
        Folder to write into (created if missing).
    only : list of str, optional
        Names to make; all registered figures by default.
    dpi : int
        Resolution of the PNG files.
    """
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt

    from ..plotting import set_style

    set_style()
    todo = names() if not only else [get(n).name for n in only]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for name in todo:
        fig = make(name)
        path = out / f"{name}.png"
        fig.savefig(path, dpi=dpi, metadata={"Software": None})
        plt.close(fig)
        written.append(path)
    return written
