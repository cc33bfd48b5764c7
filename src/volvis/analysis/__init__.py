"""What a volume's values say, below every front end: histograms, materials, automatic TFs.

Only the model and NumPy are used; the GUI's editors, the command line and the HTML report all
read from here.
"""
