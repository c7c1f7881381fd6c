"""Analysis of run folders and `.kwy` logs: learning curves and window statistics (spec §14.2)."""
