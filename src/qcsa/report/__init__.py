"""Tables (LaTeX + tidy CSV) and figures."""
