"""Shared matplotlib setup of the plot_*.py scripts: a headless backend and figures that are
byte-reproducible (fixed SVG ids, no creation date), so re-plotting unchanged data changes no
file. Import `plt` and `save` from here instead of matplotlib directly."""
import matplotlib

matplotlib.use("Agg")
matplotlib.rcParams["svg.hashsalt"] = "jamfam"
import matplotlib.pyplot as plt  # noqa: E402,F401


def save(fig, path, dpi=150):
    """Write fig to PATH.png and PATH.svg (path without extension), then close it."""
    fig.tight_layout()
    for ext in ("png", "svg"):
        fig.savefig(f"{path}.{ext}", dpi=dpi, metadata={"Date": None} if ext == "svg" else {})
    plt.close(fig)
