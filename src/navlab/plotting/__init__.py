"""Figures. Everything draws with matplotlib's Agg backend; nothing needs a display."""
