"""Plots of pipetrack results (matplotlib is imported inside each function)."""
