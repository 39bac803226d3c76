"""Looking at results: matplotlib figures (plots.py) and, later, the interactive viser app."""
