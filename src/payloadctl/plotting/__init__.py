"""Figures (matplotlib). Nothing in the core imports this package; it imports the core.

One module per family: ``paper`` (Figs. 3, 5, 6 and adaptation), ``montecarlo``, ``sweep``.
"""
