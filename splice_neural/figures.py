"""Figures for reports and training curves, without touching matplotlib's global state.

matplotlib is an optional extra (``pip install matplotlib``, part of ``.[dev]``). A
:class:`matplotlib.figure.Figure` built directly renders through its own Agg canvas,
so no module here calls ``matplotlib.use`` or keeps pyplot's global figure list.
"""

from __future__ import annotations

from typing import Any

from splice_core.errors import MissingDependencyError


def require_figures(purpose: str) -> None:
    """Fail now, with the install command, if matplotlib is missing (before hours of work
    that end in a figure)."""
    new_figure(purpose)


def new_figure(purpose: str, **figure_kwargs: Any) -> Any:
    """A fresh ``matplotlib.figure.Figure`` (figsize etc. as keywords).

    Args:
        purpose: what the figure is for, named in the error when matplotlib is missing.
    Raises:
        MissingDependencyError: matplotlib is not installed.
    """
    try:
        from matplotlib.figure import Figure
    except ModuleNotFoundError as error:
        raise MissingDependencyError(
            f"{purpose} needs matplotlib, which is not installed: pip install matplotlib "
            "(or install SPLICE with its dev extra: pip install -e '.[dev]')"
        ) from error
    return Figure(**figure_kwargs)


def colormap(name: str) -> Any:
    """A registered matplotlib colormap by name (no pyplot)."""
    from matplotlib import colormaps

    return colormaps[name]
