"""Reports on a volume: the exploration of every technique, its HTML page and histogram plots.

The analysis they draw on (histograms, materials, automatic transfer functions) is
:mod:`volvis.analysis`, which the GUI reuses; the exploration renders.
"""
