"""Write a matplotlib figure as PNG and PDF."""

from __future__ import annotations

from pathlib import Path


def save_figure(fig, out: Path, dpi: int = 130) -> list[Path]:
    """Save ``fig`` to ``out``.png and ``out``.pdf (parents created), close it. The PDF
    carries no creation date, so that an unchanged figure rebuilds to the same bytes (a
    ``make figures`` then changes in git only the figures whose content changed)."""
    import matplotlib.pyplot as plt

    out.parent.mkdir(parents=True, exist_ok=True)
    paths = [out.with_suffix(".png"), out.with_suffix(".pdf")]
    for p in paths:
        meta = {"CreationDate": None} if p.suffix == ".pdf" else None
        fig.savefig(p, dpi=dpi, bbox_inches="tight", metadata=meta)
    plt.close(fig)
    return paths
