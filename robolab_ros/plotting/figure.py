"""The one place matplotlib is set up: an Agg-backed Figure without pyplot, and PNG output."""

from pathlib import Path


def new_figure(nrows=1, ncols=1, *, size=(7.0, 4.5), sharex=False, squeeze=True,
               layout='constrained'):
    """``(fig, axes)`` on an Agg canvas (no display, no pyplot global state).

    ``layout=None`` skips the constrained layout (seconds for a grid of a dozen axes); place
    the axes with ``fig.subplots_adjust`` then.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=size, layout=layout)
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, sharex=sharex, squeeze=squeeze)
    return fig, axes


def save_png(fig, path, dpi=100):
    """Write ``fig`` to ``path`` as PNG (parent directories created); returns the Path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, format='png', dpi=dpi)
    return path


def find_artist(fig, gid):
    """The artists of ``fig`` (all axes) whose gid is ``gid``, in drawing order."""
    found = []
    for ax in fig.axes:
        for artist in ax.get_children():
            if artist.get_gid() == gid:
                found.append(artist)
    return found
