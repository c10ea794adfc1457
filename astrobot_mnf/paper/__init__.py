"""Reproduction of the seed paper's simulations (Tables 1-2, trajectory figures)."""
