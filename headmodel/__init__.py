"""headmodel."""
