"""Draw docs/img/import_graph.png: neurojax's packages stacked by layer, one arrow per package-to-package import.

Run from the repository root: python docs/import_graph.py. The layers and the import walk are those of
tests/test_layers.py, so the picture shows what that test checks.
"""
import sys
import textwrap
from collections import defaultdict
from pathlib import Path

from matplotlib.figure import Figure
from matplotlib.patches import FancyArrowPatch, FancyBboxPatch

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests"))
import test_layers as L  # noqa: E402

ROWS = [("neurojax.cli",), ("neurojax.sweeps",), ("neurojax.experiments",), ("neurojax.bridges",), ("neurojax.paper", "robot"),
        ("neurojax.loihi",), ("neurojax.engine",)]


def package_edges() -> dict[tuple[str, str], int]:
    edges: dict[tuple[str, str], int] = defaultdict(int)
    for mod, deps in L.GRAPH.items():
        src = L.layer_of(mod)
        for dep in deps:
            dst = L.layer_of(dep)
            if src != dst and src != "neurojax":
                edges[(src, dst)] += 1
    return edges


def modules_of(layer: str) -> list[str]:
    return sorted({m[len(layer) + 1:].split(".")[0] for m in L.MODULES if m.startswith(layer + ".")})


def main() -> None:
    fig = Figure(figsize=(11, 1.3 * len(ROWS) + 0.6), dpi=110)
    ax = fig.add_axes([0, 0, 1, 1])
    ax.set_xlim(0, 11)
    ax.set_ylim(0, len(ROWS) * 1.5)
    ax.axis("off")
    centre = {}
    for r, row in enumerate(ROWS):
        y = (len(ROWS) - 1 - r) * 1.5 + 0.3
        width = 10.2 / len(row)
        for i, layer in enumerate(row):
            x = 0.4 + i * width
            w = width - 0.3
            ax.add_patch(FancyBboxPatch((x, y), w, 0.9, boxstyle="round,pad=0.02", fc="#eef3fb", ec="#3a5a8c"))
            ax.text(x + 0.1, y + 0.72, layer.replace("neurojax.", "neurojax/") + "/", fontsize=10, weight="bold",
                    va="center")
            mods = textwrap.fill(", ".join(modules_of(layer)), width=int(w * 15))
            ax.text(x + 0.1, y + 0.3, mods, fontsize=7, va="center", color="0.25")
            centre[layer] = (x + w / 2, y)
    order = [layer for row in ROWS for layer in row]
    for (src, dst), n in sorted(package_edges().items()):
        (x0, y0), (x1, y1) = centre[src], centre[dst]
        x0 += 0.35 * (order.index(dst) - 3)      # spread the arrows: each target leaves from its own point
        x1 += 0.35 * (order.index(src) - 2)      # and each source arrives at its own point
        ax.add_patch(FancyArrowPatch((x0, y0), (x1, y1 + 0.9), arrowstyle="-|>", mutation_scale=12,
                                     color="#c0392b" if y1 >= y0 else "0.35", lw=0.6 + 0.15 * min(n, 10),
                                     connectionstyle="arc3,rad=0.08", alpha=0.7))
    ax.text(0.4, len(ROWS) * 1.5 - 0.12, "imports point down only (tests/test_layers.py); arrow width: number of "
            "module imports", fontsize=8, color="0.3")
    out = ROOT / "docs" / "img" / "import_graph.png"
    fig.savefig(out)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
