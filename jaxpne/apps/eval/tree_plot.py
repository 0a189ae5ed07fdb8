"""Drawing a search tree (``jaxpne tree``): networkx graph, networkx layout, matplotlib rendering.

Nodes are coloured by priority level, sub-goal nodes (``r = 1``: the node made a goal atom true) are
drawn as diamonds with a black rim, the plan's path is drawn in red. The layout is networkx's
``bfs_layout`` (one row per depth, siblings in creation order, so a tree is drawn without crossings);
nothing here computes positions by itself.
"""

from __future__ import annotations

import contextlib

from pathlib import Path

import numpy as np

MAX_DRAWN_NODES = 5000  # a bigger figure is unreadable; jaxpne tree refuses larger --max-nodes


def tree_graph(parent: np.ndarray, action: np.ndarray, level: np.ndarray, reward: np.ndarray,
               plan_nodes: list[int], action_names: tuple[str, ...] = ()):
    """``networkx.DiGraph`` of a search tree (one node per tree node, edges parent -> child).

    Node attributes: ``level``, ``subgoal`` (r = 1), ``on_plan``; edge attribute ``action`` (its name
    when ``action_names`` is given) and ``on_plan``.
    """
    import networkx as nx

    on_plan = set(int(i) for i in plan_nodes)
    graph = nx.DiGraph()
    for i in range(len(parent)):
        graph.add_node(i, level=int(level[i]), subgoal=bool(reward[i]), on_plan=i in on_plan)
        if parent[i] >= 0:
            a = int(action[i])
            graph.add_edge(int(parent[i]), i, action=action_names[a] if action_names else a,
                           on_plan=i in on_plan and int(parent[i]) in on_plan)
    return graph


def draw_tree(graph, out: str | Path, title: str = "", labels: bool | None = None, files=None) -> Path:
    """Write ``graph`` (from :func:`tree_graph`) as PNG or SVG (by the suffix of ``out``); with
    ``files`` (:class:`jaxpne.core.inputs.OutputFiles`) staged with the command's other outputs."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import networkx as nx
    from matplotlib.lines import Line2D

    out = Path(out)
    n = graph.number_of_nodes()
    pos = nx.bfs_layout(graph, 0, align="horizontal")
    pos = {k: (x, -y) for k, (x, y) in pos.items()}  # bfs_layout puts the root at the bottom
    depth = max(nx.shortest_path_length(graph, 0).values(), default=0)
    width = max(6.0, min(40.0, 0.35 * max(_row_sizes(graph))))
    fig, ax = plt.subplots(figsize=(width, max(3.0, 0.9 * (depth + 1))))
    levels = np.array([graph.nodes[i]["level"] for i in graph.nodes])
    cmap = plt.get_cmap("viridis", max(int(levels.max()) + 1, 2))
    plan_edges = [e for e in graph.edges if graph.edges[e]["on_plan"]]
    other_edges = [e for e in graph.edges if not graph.edges[e]["on_plan"]]
    size = 260 if n <= 60 else 60 if n <= 600 else 12
    nx.draw_networkx_edges(graph, pos, edgelist=other_edges, ax=ax, edge_color="#999999", arrows=False,
                           width=0.8)
    nx.draw_networkx_edges(graph, pos, edgelist=plan_edges, ax=ax, edge_color="red", arrows=False, width=2.5)
    for subgoal, shape in ((False, "o"), (True, "D")):
        nodes = [i for i in graph.nodes if graph.nodes[i]["subgoal"] == subgoal]
        nx.draw_networkx_nodes(graph, pos, nodelist=nodes, ax=ax, node_shape=shape, node_size=size,
                               node_color=[cmap(graph.nodes[i]["level"]) for i in nodes],
                               edgecolors=["red" if graph.nodes[i]["on_plan"] else "black" for i in nodes]
                               if subgoal else "none", linewidths=2.0 if subgoal else 0.0)
    if labels if labels is not None else n <= 60:
        nx.draw_networkx_labels(graph, pos, {i: str(graph.nodes[i]["level"]) for i in graph.nodes}, ax=ax,
                                font_size=7, font_color="white")
    handles = [Line2D([], [], marker="o", ls="", color=cmap(k), label=f"level {k}")
               for k in range(int(levels.max()) + 1)]
    handles += [Line2D([], [], marker="D", ls="", mfc="white", mec="black", label="sub-goal node (r = 1)"),
                Line2D([], [], color="red", lw=2.5, label="plan")]
    ax.legend(handles=handles, loc="upper left", bbox_to_anchor=(1.0, 1.0), fontsize=8, frameon=False)
    ax.set_title(title, fontsize=9)
    ax.axis("off")
    fig.tight_layout()
    from jaxpne.core.inputs import OutputFiles

    try:
        with (contextlib.nullcontext(files) if files is not None else OutputFiles()) as staged:
            with staged.open(out, "--" + out.suffix.lstrip(".").lower(), binary=True) as f:
                fig.savefig(f, format=out.suffix.lstrip(".").lower(), dpi=110)
    finally:
        plt.close(fig)
    return out


def _row_sizes(graph) -> list[int]:
    import networkx as nx

    return [len(layer) for layer in nx.bfs_layers(graph, 0)]
