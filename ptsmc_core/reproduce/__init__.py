"""Reproductions of the paper's examples, figures and tables."""
