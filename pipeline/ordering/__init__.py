"""The placement order: dependency, closure and Hasse matrices (networkx)."""

from pipeline.ordering.order import PlacementOrder, placement_order

__all__ = ["PlacementOrder", "placement_order"]
