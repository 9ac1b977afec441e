"""Write a matplotlib figure as PNG and PDF."""

from __future__ import annotations

from pathlib import Path


def write_figure(fig, path: Path, dpi: int = 130, **kwargs) -> Path:
    """Write ``fig`` to ``path`` (its suffix picks the format; parents created). A PDF
    carries no creation date, so that an unchanged figure rebuilds to the same bytes (a
    ``make figures`` then changes in git only the figures whose content changed)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    meta = {"CreationDate": None} if path.suffix == ".pdf" else None
    fig.savefig(path, dpi=dpi, metadata=meta, **kwargs)
    return path


def save_figure(fig, out: Path, dpi: int = 130) -> list[Path]:
    """Save ``fig`` to ``out``.png and ``out``.pdf (``write_figure``), close it."""
    import matplotlib.pyplot as plt

    paths = [write_figure(fig, out.with_suffix(s), dpi, bbox_inches="tight")
             for s in (".png", ".pdf")]
    plt.close(fig)
    return paths
