"""The measurements' figures, drawn with matplotlib (no display) into PNG files."""

from __future__ import annotations

from pathlib import Path

from padl.errors import PadlError


def _figure(width: float = 5.0, height: float = 3.4):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt, *plt.subplots(figsize=(width, height), dpi=100)


def check_png(out: Path | str) -> Path:
    """`out` as a plot's path: it must end in .png (checked before any measuring starts)."""
    out = Path(out)
    if out.suffix.lower() != ".png":
        raise PadlError(f"{out}: plots are written as .png")
    return out


def _save(plt, fig, out: Path) -> Path:
    out = check_png(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    fig.tight_layout()
    fig.savefig(tmp, format="png")
    plt.close(fig)
    tmp.replace(out)
    return out


def plot_coverage(results: list[dict], labels: list[str], out: Path) -> Path:
    """Coverage curves of one or more `evaluate_coverage` results in one figure."""
    plt, fig, ax = _figure()
    for result, label in zip(results, labels):
        ax.plot(result["eps"], result["coverage"], label=f"{label} (AUC {result['auc']:.3f})")
    ax.set_xlabel("eps (normalised feature distance)")
    ax.set_ylabel("coverage")
    top = max(max(r["coverage"]) for r in results)
    ax.set_ylim(0, 1 if top > 0.5 else max(0.05, 1.15 * top))  # low curves get a zoomed axis (labelled)
    ax.set_xlim(result["eps"][0], result["eps"][-1])
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=8)
    return _save(plt, fig, out)


def plot_interpolation(result: dict, out: Path) -> Path:
    """Forward speed, pelvis height and fall rate against t of an `evaluate_interpolation` result."""
    plt, fig, ax = _figure(6.0, 3.4)
    t = result["t"]
    ax.plot(t, result["forward_speed"], "o-", label="forward speed (m/s)")
    ax.plot(t, result["pelvis_height"], "s-", label="pelvis height (m)")
    ax.plot(t, result["fall_rate"], "^-", label="fall rate")
    ax.set_xlabel(f"t: {result['from']!r} (0) to {result['to']!r} (1)")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return _save(plt, fig, out)


def plot_bars(values: dict[str, float], ylabel: str, out: Path) -> Path:
    """One bar per key (e.g. success rates per skill command)."""
    plt, fig, ax = _figure(6.0, 3.4)
    names = list(values)
    ax.bar(range(len(names)), [values[n] for n in names])
    ax.set_xticks(range(len(names)), names, rotation=30, ha="right", fontsize=7)
    ax.set_ylabel(ylabel)
    ax.set_ylim(0, 1)
    ax.grid(alpha=0.3, axis="y")
    return _save(plt, fig, out)
