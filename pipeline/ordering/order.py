"""From overlaps and stacking order to the dependency matrices of the contract.

``direct[i][j] = 1`` when plies i and j overlap and j lies later (above) in the
stacking order; ``closure`` is its transitive closure, ``hasse`` its transitive
reduction (``[i][j] = 1``: j may be placed immediately after i).
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np


@dataclass(frozen=True)
class PlacementOrder:
    direct: np.ndarray   # (n, n) int 0/1
    closure: np.ndarray  # (n, n) int 0/1
    hasse: np.ndarray    # (n, n) int 0/1


def _matrix(graph: nx.DiGraph, n: int) -> np.ndarray:
    matrix = np.zeros((n, n), dtype=int)
    edges = np.array(list(graph.edges()), dtype=int).reshape(-1, 2)
    matrix[edges[:, 0], edges[:, 1]] = 1
    return matrix


def placement_order(overlap: np.ndarray) -> PlacementOrder:
    """Matrices (n, n) from a symmetric boolean ``overlap`` (n, n) with rows in stacking order."""
    overlap = np.asarray(overlap, dtype=bool)
    n = len(overlap)
    direct = np.triu(overlap | overlap.T, k=1).astype(int)
    graph = nx.DiGraph()
    graph.add_nodes_from(range(n))
    graph.add_edges_from(zip(*np.nonzero(direct)))
    closure = nx.transitive_closure_dag(graph)
    hasse = nx.transitive_reduction(graph)
    return PlacementOrder(direct=direct, closure=_matrix(closure, n), hasse=_matrix(hasse, n))
