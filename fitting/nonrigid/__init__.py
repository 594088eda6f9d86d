"""fitting.nonrigid."""
