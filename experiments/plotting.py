"""What every figure script shares: writing a figure as PDF and PNG, atomically and reproducibly."""

from __future__ import annotations

from pathlib import Path

from matplotlib.figure import Figure

from horde.provenance import atomic_write

__all__ = ["save_figure"]


def save_figure(fig: Figure, stem: Path, dpi: int = 150) -> list[Path]:
    """Write ``stem.pdf`` and ``stem.png``; the PDF carries no creation date, so the same data
    gives the same bytes. Each file is written atomically."""
    paths = []
    for fmt in ("pdf", "png"):

        def save(tmp: Path, fmt: str = fmt) -> None:
            metadata = {"CreationDate": None} if fmt == "pdf" else None
            fig.savefig(tmp, format=fmt, dpi=dpi, metadata=metadata)

        paths.append(atomic_write(stem.with_suffix("." + fmt), save))
    return paths
