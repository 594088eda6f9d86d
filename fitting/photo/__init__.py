"""fitting.photo."""
