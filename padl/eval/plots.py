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
    """Coverage curves of one or more `evaluate_coverage` results in one figure, each with its
    AUC (and interval where the result has one); the standing start's own coverage, where the
    results give it, as a dashed line (the curve every trajectory starts from)."""
    plt, fig, ax = _figure()
    for result, label in zip(results, labels):
        ci = result.get("auc_ci")
        extra = f" [{ci[0]:.3f}, {ci[1]:.3f}]" if ci else ""
        ax.plot(result["eps"], result["coverage"], label=f"{label} (AUC {result['auc']:.3f}{extra})")
    standing = results[0].get("standing")
    if standing:
        ax.plot(results[0]["eps"], standing["coverage"], "--", color="grey",
                label=f"standing pose alone (AUC {standing['auc']:.3f})")
    ax.set_xlabel(f"eps ({results[0].get('eps_unit', 'normalised feature distance')})")
    ax.set_ylabel("coverage")
    top = max(max(r["coverage"]) for r in results)
    ax.set_ylim(0, 1 if top > 0.5 else max(0.05, 1.15 * top))  # low curves get a zoomed axis (labelled)
    ax.set_xlim(result["eps"][0], result["eps"][-1])
    ax.grid(alpha=0.3)
    ax.legend(loc="lower right", fontsize=7)
    return _save(plt, fig, out)


def plot_confusion(result: dict, out: Path) -> Path:
    """The skill confusion of an `evaluate_skills` result as a heat map: the caption's clip down,
    the best-covered clip across, each row's share of that clip's trajectories."""
    import numpy as np

    clips = list(result["clips"])
    across = clips + sorted({b for row in result["confusion"].values() for b in row} - set(clips))
    table = np.zeros((len(clips), len(across)))
    for i, clip in enumerate(clips):
        row = result["confusion"].get(clip, {})
        total = sum(row.values())
        for j, best in enumerate(across):
            table[i, j] = row.get(best, 0) / total if total else 0.0
    size = 2.0 + 0.28 * max(len(clips), len(across))
    plt, fig, ax = _figure(size + 1.0, size)
    image = ax.imshow(table, vmin=0.0, vmax=1.0, cmap="viridis")
    ax.set_xticks(range(len(across)), across, rotation=60, ha="right", fontsize=7)
    ax.set_yticks(range(len(clips)), clips, fontsize=7)
    ax.set_xlabel("best-covered clip")
    ax.set_ylabel("caption's clip")
    ax.set_title(f"top-1 {result['top1']:.2f}, fall rate {result['fall_rate']:.2f}", fontsize=9)
    fig.colorbar(image, ax=ax, fraction=0.04, label="share of the clip's trajectories")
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
