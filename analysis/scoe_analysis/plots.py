"""Figure helpers: matplotlib without a display, and curves over seeds.

Every figure module draws through these, so a figure of the paired runs and
one of a sweep show seeds, means and bands the same way.
"""

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402,F401  (re-exported)
import numpy as np  # noqa: E402

MODE_COLORS = {"scoe": "tab:red", "random": "tab:blue"}


def band(ax, curves, x, y, label, color):
    """Every seed's curve faint, the mean bold, one sd band around it.

    curves: {seed: {column: numpy array}} (loader.read_curve).
    """
    if not curves:
        return
    for c in curves.values():
        ax.plot(c[x], c[y], color=color, alpha=0.25, lw=0.8)
    n = min(len(c[y]) for c in curves.values())
    ys = np.stack([c[y][:n] for c in curves.values()])
    xs = np.stack([c[x][:n] for c in curves.values()]).mean(axis=0)
    mean, sd = ys.mean(axis=0), ys.std(axis=0, ddof=1) if len(ys) > 1 else 0
    ax.plot(xs, mean, color=color, lw=2.2, label=f"{label} ({len(curves)} seeds)")
    ax.fill_between(xs, mean - sd, mean + sd, color=color, alpha=0.12)


def save(fig, path, dpi=110):
    """Lays out, writes and closes a figure."""
    fig.tight_layout()
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
