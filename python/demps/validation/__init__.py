"""Validation cases: each runs a shipped case, measures it against an
analytic solution or experiment, and draws the figures of docs/."""

from pathlib import Path


def save_figure(fig, out: str | Path, name: str, dpi: int = 120) -> Path:
    """Lay `fig` out, write it as out/name (making the folder) and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    path = Path(out) / name
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return path
