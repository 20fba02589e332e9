"""Widget panels for the notebooks. Each panel's callbacks are plain functions, tested directly."""
