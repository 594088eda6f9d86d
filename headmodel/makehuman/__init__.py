"""headmodel.makehuman."""
