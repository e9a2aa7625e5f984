"""A campaign's summary: success rate by each swept key, medians of the main metrics, success maps as PNG.

``harpy-wbc report DIR`` prints the summary as markdown tables, writes it to ``DIR/report.md`` and draws
``DIR/success_<key>.png`` (one swept key) and ``DIR/success_<key1>_<key2>.png`` (each pair of swept keys).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np

from harpy_wbc.campaigns.table import read_table
from harpy_wbc.errors import ParameterError

MAIN_METRICS = ("mean_speed_mps", "max_foot_slip_m", "max_friction_ratio", "thrust_energy_j", "max_roll_deg",
                "controller_tick_us_median", "run_wall_time_s")


def swept(rows: list[dict]) -> list[str]:
    """The ``param_`` columns with more than one value, by name without the prefix."""
    names = [c for c in rows[0] if c.startswith("param_")] if rows else []
    return [c[6:] for c in names if len({repr(r.get(c)) for r in rows}) > 1]


def _label(value) -> str:
    if isinstance(value, bool):
        return "on" if value else "off"
    if isinstance(value, float):
        return f"{value:g}"
    return str(value)


def _ok(row) -> bool:
    return bool(row.get("success")) and row.get("error") is None


MAX_LEVELS = 8  # a key with more values than this (random draws) is binned into BINS ranges
BINS = 4


def _levels(rows: list[dict], key: str):
    """A function giving each row's level of ``key``: its value, or its range among BINS equal ranges."""
    values = [r.get(f"param_{key}") for r in rows]
    numbers = [v for v in values if isinstance(v, (int, float)) and not isinstance(v, bool)]
    if len(set(values)) <= MAX_LEVELS or len(numbers) != len(values):
        return lambda r: r.get(f"param_{key}")
    edges = np.linspace(min(numbers), max(numbers), BINS + 1)

    def level(r):
        i = min(int(np.searchsorted(edges, r.get(f"param_{key}"), side="right")) - 1, BINS - 1)
        return f"{edges[i]:.3g} .. {edges[i + 1]:.3g}"
    return level


def success_table(rows: list[dict], keys: list[str]) -> str:
    """Markdown: runs and successes for each combination of ``keys``' values (random draws binned in ranges)."""
    groups: dict = {}
    levels = [_levels(rows, k) for k in keys]
    for row in rows:
        groups.setdefault(tuple(level(row) for level in levels), []).append(row)
    lines = ["| " + " | ".join(keys) + " | runs | success | rate |", "|" + "---|" * (len(keys) + 3)]
    for combo in sorted(groups, key=lambda c: tuple((v is None, v if not isinstance(v, str) else 0, str(v)) for v in c)):
        group = groups[combo]
        ok = sum(_ok(r) for r in group)
        lines.append("| " + " | ".join(_label(v) for v in combo) + f" | {len(group)} | {ok} | {ok / len(group):.2f} |")
    return "\n".join(lines)


def medians(rows: list[dict]) -> str:
    """Markdown: median and range of the main metrics over the runs that ran."""
    lines = ["| metric | median | min | max |", "|---|---|---|---|"]
    for name in MAIN_METRICS:
        values = np.array([r[name] for r in rows if isinstance(r.get(name), (int, float)) and r.get(name) is not None],
                          dtype=float)
        if values.size:
            lines.append(f"| {name} | {np.median(values):.4g} | {values.min():.4g} | {values.max():.4g} |")
    return "\n".join(lines)


def success_scatter(rows: list[dict], x: str, y: str, path: Path) -> Path:
    """A PNG of each run at its two keys' values, green where it succeeded, red where it did not."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    for ok, color, label in ((True, "tab:green", "success"), (False, "tab:red", "failed")):
        pts = [(r[f"param_{x}"], r[f"param_{y}"]) for r in rows if _ok(r) == ok]
        if pts:
            ax.scatter(*zip(*pts), c=color, s=22, label=f"{label} ({len(pts)})")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(f"{rows[0]['scenario']}: each run over {x} and {y}", fontsize=10)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def success_map(rows: list[dict], x: str, y: str, path: Path) -> Path:
    """A PNG of the success rate over two keys' values (each cell: successes / runs); random draws: a scatter."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if any(len({r.get(f"param_{k}") for r in rows}) > MAX_LEVELS for k in (x, y)):
        return success_scatter(rows, x, y, path)

    xs = sorted({r.get(f"param_{x}") for r in rows}, key=lambda v: (isinstance(v, str), v))
    ys = sorted({r.get(f"param_{y}") for r in rows}, key=lambda v: (isinstance(v, str), v))
    rate = np.full((len(ys), len(xs)), np.nan)
    text = {}
    for (i, vy), (j, vx) in itertools.product(enumerate(ys), enumerate(xs)):
        group = [r for r in rows if r.get(f"param_{x}") == vx and r.get(f"param_{y}") == vy]
        if group:
            ok = sum(_ok(r) for r in group)
            rate[i, j] = ok / len(group)
            text[i, j] = f"{ok}/{len(group)}"
    fig, ax = plt.subplots(figsize=(max(5.5, 1.5 + 0.9 * len(xs)), max(3.5, 1.2 + 0.6 * len(ys))))
    image = ax.imshow(rate, cmap="RdYlGn", vmin=0.0, vmax=1.0, aspect="auto", origin="lower")
    for (i, j), label in text.items():
        ax.text(j, i, label, ha="center", va="center", fontsize=8)
    ax.set_xticks(range(len(xs)), [_label(v) for v in xs])
    ax.set_yticks(range(len(ys)), [_label(v) for v in ys])
    ax.set_xlabel(x)
    ax.set_ylabel(y)
    ax.set_title(f"{rows[0]['scenario']}: success over {x} and {y}", fontsize=10)
    fig.colorbar(image, ax=ax, label="success rate")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


def report(directory: str | Path, by: list[str] | None = None) -> tuple[str, list[Path]]:
    """The summary's markdown and the PNGs written (into ``directory``)."""
    directory = Path(directory)
    rows = read_table(directory).to_pylist()
    if not rows:
        raise ParameterError(f"{directory}: no campaign table here (expected {directory / 'runs'}/part-*.parquet)")
    keys = swept(rows)
    for key in by or []:
        if f"param_{key}" not in rows[0]:
            raise ParameterError(f"--by {key}: not a key of this campaign (its keys: {', '.join(keys)})")
    errors = [r for r in rows if r.get("error") is not None]
    ok = sum(_ok(r) for r in rows)
    parts = [f"# {rows[0]['scenario']}: {len(rows)} runs, {ok} succeeded ({ok / len(rows):.0%}), {len(errors)} errors", ""]
    if by:
        parts += [f"## Success by {', '.join(by)}", "", success_table(rows, by), ""]
    for key in keys:
        parts += [f"## Success by {key}", "", success_table(rows, [key]), ""]
    parts += ["## The main metrics", "", medians(rows), ""]
    if errors:
        parts += ["## Errors", ""] + [f"- `{r['run_key']}`: {r['error']}" for r in errors[:20]] + [""]
    pngs = [success_map(rows, x, y, directory / f"success_{x}_{y}.png") for x, y in itertools.combinations(keys[:3], 2)]
    text = "\n".join(parts)
    (directory / "report.md").write_text(text + "\n")
    return text, pngs
