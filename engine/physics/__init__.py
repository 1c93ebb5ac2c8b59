"""Physics terms as small numba functions: one module per concept, called by the pair loops."""
