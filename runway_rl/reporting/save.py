"""Write a matplotlib figure as PNG and PDF."""

from __future__ import annotations

from pathlib import Path


def save_figure(fig, out: Path, dpi: int = 130) -> list[Path]:
    """Save ``fig`` to ``out``.png and ``out``.pdf (parents created), close it."""
    import matplotlib.pyplot as plt

    out.parent.mkdir(parents=True, exist_ok=True)
    paths = [out.with_suffix(".png"), out.with_suffix(".pdf")]
    for p in paths:
        fig.savefig(p, dpi=dpi, bbox_inches="tight")
    plt.close(fig)
    return paths
