"""Layer 4, what a run leaves behind: results.csv, metrics, figures, progress."""
