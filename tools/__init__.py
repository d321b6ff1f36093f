"""Command line, experiments and log tools (may import every other package)."""
