"""Reports on a volume: automatic transfer functions, histogram plots, the exploration page.

:mod:`volvis.report.auto_tf` needs only the model (the GUI reuses it); the exploration renders.
"""
