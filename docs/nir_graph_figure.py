"""Draw the shipped classifier's NIR graph (nodes by type, edges as arrows): docs/img/nir_classifier_graph.png.

Run from anywhere: `python docs/nir_graph_figure.py` (needs the nir extra).
"""
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
from neurojax.bridges import networks, to_nir  # noqa: E402

OUT = ROOT / "docs" / "img" / "nir_classifier_graph.png"
COLOURS = {"Input": "#9ecae1", "Output": "#9ecae1", "CubaLIF": "#fdae6b", "Conv2d": "#a1d99b",
           "SumPool2d": "#c7e9c0", "Linear": "#a1d99b", "Scale": "#c7e9c0", "Flatten": "#d9d9d9"}


def order(graph) -> list[str]:
    """Nodes in the order of the chain, from the Input along the edges."""
    succ = dict(graph.edges)
    node = next(k for k, n in graph.nodes.items() if type(n).__name__ == "Input")
    seen = [node]
    while node in succ:
        node = succ[node]
        seen.append(node)
    return seen


def label(name: str, node) -> str:
    kind = type(node).__name__
    meta = node.metadata.get("loihi") if node.metadata else None
    if kind == "CubaLIF":
        shape = "x".join(str(s) for s in node.v_threshold.shape)
        return f"{name}\nCubaLIF {shape}\ndu {meta['du']} dv {meta['dv']} vth {meta['vth']}"
    if kind in ("Conv2d", "Linear"):
        return f"{kind}\n{'x'.join(str(s) for s in node.weight.shape)}"
    return kind


def main() -> None:
    exp = networks.classifier()
    graph = to_nir(exp.net, exp.outputs, input_shapes=exp.input_shapes)
    names = order(graph)
    fig, ax = plt.subplots(figsize=(6, 0.9 * len(names) + 0.6))
    for i, name in enumerate(names):
        node = graph.nodes[name]
        y = len(names) - 1 - i
        ax.text(0.5, y, label(name, node), ha="center", va="center", fontsize=7.5,
                bbox=dict(boxstyle="round,pad=0.35", fc=COLOURS.get(type(node).__name__, "white"), ec="0.3"))
        if i:
            ax.annotate("", xy=(0.5, y + 0.32), xytext=(0.5, y + 0.68), arrowprops=dict(arrowstyle="->", color="0.3"))
    ax.set_xlim(0, 1)
    ax.set_ylim(-0.7, len(names) - 0.3)
    ax.axis("off")
    ax.set_title(f"the shipped classifier as a NIR graph: {len(graph.nodes)} nodes, {len(graph.edges)} edges",
                 fontsize=9)
    OUT.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT, dpi=130, bbox_inches="tight")
    print(f"wrote {OUT}")


if __name__ == "__main__":
    main()
