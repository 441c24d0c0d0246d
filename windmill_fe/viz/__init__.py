"""Plots (matplotlib, headless) and off-screen 3D rendering (pyvista)."""
