"""fitting.scan."""
