"""The painted grid of the synthetic photos: the generic head's own grid definition.

The definition lives in :mod:`headmodel.grid` so that the photo fit (``fitting``, which may
not import ``pipeline``) labels exactly the lines the photo generator paints.
"""

from headmodel.grid import edge_loops, grid_edges, grid_nodes

__all__ = ["edge_loops", "grid_edges", "grid_nodes"]
